<!DOCTYPE qgis PUBLIC 'http://mrcc.com/qgis.dtd' 'SYSTEM'>
<qgis hasScaleBasedVisibilityFlag="0" version="3.22.16-Białowieża" minScale="1e+08" maxScale="0" styleCategories="AllStyleCategories">
  <flags>
    <Identifiable>1</Identifiable>
    <Removable>1</Removable>
    <Searchable>1</Searchable>
    <Private>0</Private>
  </flags>
  <temporal enabled="0" fetchMode="0" mode="0">
    <fixedRange>
      <start></start>
      <end></end>
    </fixedRange>
  </temporal>
  <customproperties>
    <Option type="Map">
      <Option type="QString" value="Value" name="identify/format"/>
    </Option>
  </customproperties>
  <pipe-data-defined-properties>
    <Option type="Map">
      <Option type="QString" value="" name="name"/>
      <Option name="properties"/>
      <Option type="QString" value="collection" name="type"/>
    </Option>
  </pipe-data-defined-properties>
  <pipe>
    <provider>
      <resampling enabled="false" zoomedOutResamplingMethod="nearestNeighbour" maxOversampling="2" zoomedInResamplingMethod="nearestNeighbour"/>
    </provider>
    <rasterrenderer type="singlebandpseudocolor" band="1" classificationMax="6789.5" nodataColor="" alphaBand="-1" opacity="1" classificationMin="-1234.5">
      <minMaxOrigin>
        <limits>None</limits>
        <extent>WholeRaster</extent>
        <statAccuracy>Estimated</statAccuracy>
        <cumulativeCutLower>0.02</cumulativeCutLower>
        <cumulativeCutUpper>0.98</cumulativeCutUpper>
        <stdDevFactor>2</stdDevFactor>
      </minMaxOrigin>
      <rastershader>
        <colorrampshader colorRampType="INTERPOLATED" minimumValue="-1234.5" labelPrecision="6" clip="0" maximumValue="6789.5" classificationMode="1">
          <colorramp type="gradient" name="[source]">
            <Option type="Map">
              <Option type="QString" value="68,1,84,255" name="color1"/>
              <Option type="QString" value="253,231,37,255" name="color2"/>
              <Option type="QString" value="0" name="discrete"/>
              <Option type="QString" value="gradient" name="rampType"/>
              <Option type="QString" value="0.0196078;70,8,92,255:0.0392157;71,16,99,255:0.0588235;72,23,105,255:0.0784314;72,29,111,255:0.0980392;72,36,117,255:0.117647;71,42,122,255:0.137255;70,48,126,255:0.156863;69,55,129,255:0.176471;67,61,132,255:0.196078;65,66,135,255:0.215686;63,72,137,255:0.235294;61,78,138,255:0.254902;58,83,139,255:0.27451;56,89,140,255:0.294118;53,94,141,255:0.313725;51,99,141,255:0.333333;49,104,142,255:0.352941;46,109,142,255:0.372549;44,113,142,255:0.392157;42,118,142,255:0.411765;41,123,142,255:0.431373;39,128,142,255:0.45098;37,132,142,255:0.470588;35,137,142,255:0.490196;33,142,141,255:0.509804;32,146,140,255:0.529412;31,151,139,255:0.54902;30,156,137,255:0.568627;31,161,136,255:0.588235;33,165,133,255:0.607843;36,170,131,255:0.627451;40,174,128,255:0.647059;46,179,124,255:0.666667;53,183,121,255:0.686275;61,188,116,255:0.705882;70,192,111,255:0.72549;80,196,106,255:0.745098;90,200,100,255:0.764706;101,203,94,255:0.784314;112,207,87,255:0.803922;124,210,80,255:0.823529;137,213,72,255:0.843137;149,216,64,255:0.862745;162,218,55,255:0.882353;176,221,47,255:0.901961;189,223,38,255:0.921569;202,225,31,255:0.941176;216,226,25,255:0.960784;229,228,25,255:0.980392;241,229,29,255" name="stops"/>
            </Option>
            <prop v="68,1,84,255" k="color1"/>
            <prop v="253,231,37,255" k="color2"/>
            <prop v="0" k="discrete"/>
            <prop v="gradient" k="rampType"/>
            <prop v="0.0196078;70,8,92,255:0.0392157;71,16,99,255:0.0588235;72,23,105,255:0.0784314;72,29,111,255:0.0980392;72,36,117,255:0.117647;71,42,122,255:0.137255;70,48,126,255:0.156863;69,55,129,255:0.176471;67,61,132,255:0.196078;65,66,135,255:0.215686;63,72,137,255:0.235294;61,78,138,255:0.254902;58,83,139,255:0.27451;56,89,140,255:0.294118;53,94,141,255:0.313725;51,99,141,255:0.333333;49,104,142,255:0.352941;46,109,142,255:0.372549;44,113,142,255:0.392157;42,118,142,255:0.411765;41,123,142,255:0.431373;39,128,142,255:0.45098;37,132,142,255:0.470588;35,137,142,255:0.490196;33,142,141,255:0.509804;32,146,140,255:0.529412;31,151,139,255:0.54902;30,156,137,255:0.568627;31,161,136,255:0.588235;33,165,133,255:0.607843;36,170,131,255:0.627451;40,174,128,255:0.647059;46,179,124,255:0.666667;53,183,121,255:0.686275;61,188,116,255:0.705882;70,192,111,255:0.72549;80,196,106,255:0.745098;90,200,100,255:0.764706;101,203,94,255:0.784314;112,207,87,255:0.803922;124,210,80,255:0.823529;137,213,72,255:0.843137;149,216,64,255:0.862745;162,218,55,255:0.882353;176,221,47,255:0.901961;189,223,38,255:0.921569;202,225,31,255:0.941176;216,226,25,255:0.960784;229,228,25,255:0.980392;241,229,29,255" k="stops"/>
          </colorramp>
          <item label="-1235" alpha="255" value="-1234.5" color="#440154"/>
          <item label="-1077" alpha="255" value="-1077.1670128" color="#46085c"/>
          <item label="-919.8" alpha="255" value="-919.8332232" color="#471063"/>
          <item label="-762.5" alpha="255" value="-762.500236" color="#481769"/>
          <item label="-605.2" alpha="255" value="-605.1664464" color="#481d6f"/>
          <item label="-447.8" alpha="255" value="-447.8334592" color="#482475"/>
          <item label="-290.5" alpha="255" value="-290.50047199999995" color="#472a7a"/>
          <item label="-133.2" alpha="255" value="-133.16588000000002" color="#46307e"/>
          <item label="24.17" alpha="255" value="24.168711999999914" color="#453781"/>
          <item label="181.5" alpha="255" value="181.50330399999984" color="#433d84"/>
          <item label="338.8" alpha="255" value="338.829872" color="#414287"/>
          <item label="496.2" alpha="255" value="496.16446399999995" color="#3f4889"/>
          <item label="653.5" alpha="255" value="653.4990560000001" color="#3d4e8a"/>
          <item label="810.8" alpha="255" value="810.833648" color="#3a538b"/>
          <item label="968.2" alpha="255" value="968.16824" color="#38598c"/>
          <item label="1126" alpha="255" value="1125.5028320000001" color="#355e8d"/>
          <item label="1283" alpha="255" value="1282.8293999999996" color="#33638d"/>
          <item label="1440" alpha="255" value="1440.1639919999998" color="#31688e"/>
          <item label="1597" alpha="255" value="1597.498584" color="#2e6d8e"/>
          <item label="1755" alpha="255" value="1754.833176" color="#2c718e"/>
          <item label="1912" alpha="255" value="1912.1677679999998" color="#2a768e"/>
          <item label="2070" alpha="255" value="2069.50236" color="#297b8e"/>
          <item label="2227" alpha="255" value="2226.836952" color="#27808e"/>
          <item label="2384" alpha="255" value="2384.16352" color="#25848e"/>
          <item label="2541" alpha="255" value="2541.498112" color="#23898e"/>
          <item label="2699" alpha="255" value="2698.8327040000004" color="#218e8d"/>
          <item label="2856" alpha="255" value="2856.167296" color="#20928c"/>
          <item label="3014" alpha="255" value="3013.501888" color="#1f978b"/>
          <item label="3171" alpha="255" value="3170.83648" color="#1e9c89"/>
          <item label="3328" alpha="255" value="3328.1630480000003" color="#1fa188"/>
          <item label="3485" alpha="255" value="3485.4976399999996" color="#21a585"/>
          <item label="3643" alpha="255" value="3642.8322319999997" color="#24aa83"/>
          <item label="3800" alpha="255" value="3800.166824" color="#28ae80"/>
          <item label="3958" alpha="255" value="3957.501416" color="#2eb37c"/>
          <item label="4115" alpha="255" value="4114.836008" color="#35b779"/>
          <item label="4272" alpha="255" value="4272.1705999999995" color="#3dbc74"/>
          <item label="4429" alpha="255" value="4429.497168" color="#46c06f"/>
          <item label="4587" alpha="255" value="4586.83176" color="#50c46a"/>
          <item label="4744" alpha="255" value="4744.166352" color="#5ac864"/>
          <item label="4902" alpha="255" value="4901.500944" color="#65cb5e"/>
          <item label="5059" alpha="255" value="5058.835536" color="#70cf57"/>
          <item label="5216" alpha="255" value="5216.170128" color="#7cd250"/>
          <item label="5373" alpha="255" value="5373.496695999999" color="#89d548"/>
          <item label="5531" alpha="255" value="5530.831288" color="#95d840"/>
          <item label="5688" alpha="255" value="5688.16588" color="#a2da37"/>
          <item label="5846" alpha="255" value="5845.500472000001" color="#b0dd2f"/>
          <item label="6003" alpha="255" value="6002.835064" color="#bddf26"/>
          <item label="6160" alpha="255" value="6160.169656" color="#cae11f"/>
          <item label="6317" alpha="255" value="6317.496224" color="#d8e219"/>
          <item label="6475" alpha="255" value="6474.830816" color="#e5e419"/>
          <item label="6632" alpha="255" value="6632.165408000001" color="#f1e51d"/>
          <item label="6790" alpha="255" value="6789.5" color="#fde725"/>
          <rampLegendSettings useContinuousLegend="1" prefix="" direction="0" suffix="" minimumLabel="" maximumLabel="" orientation="2">
            <numericFormat id="basic">
              <Option type="Map">
                <Option type="QChar" value="" name="decimal_separator"/>
                <Option type="int" value="6" name="decimals"/>
                <Option type="int" value="0" name="rounding_type"/>
                <Option type="bool" value="false" name="show_plus"/>
                <Option type="bool" value="true" name="show_thousand_separator"/>
                <Option type="bool" value="false" name="show_trailing_zeros"/>
                <Option type="QChar" value="" name="thousand_separator"/>
              </Option>
            </numericFormat>
          </rampLegendSettings>
        </colorrampshader>
      </rastershader>
    </rasterrenderer>
    <brightnesscontrast brightness="0" contrast="0" gamma="1"/>
    <huesaturation invertColors="0" colorizeStrength="100" saturation="0" colorizeGreen="128" colorizeOn="0" grayscaleMode="0" colorizeBlue="128" colorizeRed="255"/>
    <rasterresampler maxOversampling="2"/>
    <resamplingStage>resamplingFilter</resamplingStage>
  </pipe>
  <blendMode>0</blendMode>
</qgis>
