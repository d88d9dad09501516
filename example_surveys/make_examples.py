"""Rebuild the example surveys: ``python example_surveys/make_examples.py``.

Deterministic: the same seed gives the same files byte for byte.
"""

from pathlib import Path

from processing.simulate import realistic_survey

HERE = Path(__file__).resolve().parent
#: A field in UTM zone 16N (EPSG:32616); passes run 30° east of north.
ORIGIN = (500120.0, 4400450.0)
AZIMUTH = 30.0


def main():
    sim = realistic_survey(sigma2=1e-4, rho=0.0, seed=1, azimuth=AZIMUTH, origin=ORIGIN)
    sim.data.to_csv(HERE / "realistic_survey.csv", index=False, float_format="%.4f")
    sim.truth.to_csv(HERE / "realistic_survey_truth.csv", index=False, float_format="%.5f")
    print(f"wrote {len(sim.data)} fixes to {HERE / 'realistic_survey.csv'}")


if __name__ == "__main__":
    main()
