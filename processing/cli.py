"""The ``cartgps`` command.

Subcommands (see ``cartgps --help`` and DESIGN.md, which this follows):

* ``cartgps simulate NAME --out FILE.csv``: one of the report's simulated surveys;
* ``cartgps correct SURVEY --out OUT.gpkg``: correct the positions, write the ``fixes`` layer;
* ``cartgps process SURVEY... --out OUT``: correct, grid, pick, fit dipoles; or a campaign;
* ``cartgps report SURVEY --out DIR``: the survey report notebook, run by papermill;
* ``cartgps study {gps-filters,motion,dipole-sensitivity} --out FILE.csv``: the report's
  Monte Carlo studies (sections 4.1-4.4), on Dask.

Exit status 0 on success and 2 on bad input, with one message on stderr and no
traceback; no output file is left behind on failure.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ._cli_campaign import cmd_campaign
from ._cli_coverage import add_coverage_options, coverage_options, coverage_text
from ._cli_inputs import (
    add_positions_option,
    add_sensor_separation_option,
    number_or_text,
    read_input,
)
from ._cli_qc import add_qc_option, qc_settings_from, qc_summary
from ._validation import (
    check_correct_options,
    check_layer_columns,
    check_positions_options,
    check_process_options,
    check_report_options,
    check_sensor_separation,
    emi_gates,
)
from .errors import SurveyError, ValueRangeError
from .io import (
    FIXES_COLUMNS,
    apply_sensor_separation,
    check_geopackage_output,
    lag_applied_in_matching,
)
from .survey import ROLES

__all__ = ["main", "build_parser"]

STUDIES = ("gps-filters", "motion", "dipole-sensitivity")


def _positive_int(text):
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be a whole number >= 1, got {text}")
    return value


def _tilt_options(parser):
    parser.add_argument(
        "--antenna-height",
        type=float,
        default=None,
        metavar="M",
        help="GPS antenna height above the ground point along the mast (m, 0 to 5)",
    )
    parser.add_argument(
        "--antenna-offset",
        default=None,
        metavar="FWD,LEFT,UP",
        help="further antenna offset in the cart frame (m), e.g. 0.1,0,0",
    )
    parser.add_argument(
        "--wheelbase",
        type=number_or_text,
        default=None,
        metavar="M",
        help="front-to-rear wheel distance of the cart (m, 0.1 to 3), for the tilt from the "
        "terrain without an IMU; default 0.5 (an EM61-MK2 trailer)",
    )
    parser.add_argument(
        "--track-width",
        type=number_or_text,
        default=None,
        metavar="M",
        help="left-to-right wheel distance of the cart (m, 0.1 to 3); default 1.0 "
        "(an EM61-MK2 trailer)",
    )


def _lag_options(parser, estimated=False):
    """--lag and --lag-distance; ``estimated``: without either, the lag is estimated."""
    default = (
        "; default: estimated from the herringbone of the channels' anomalies on passes "
        "driven in opposite directions (in metres along track when the survey has no time "
        "stamps), else none"
        if estimated
        else ""
    )
    parser.add_argument(
        "--lag",
        type=number_or_text,
        default=None,
        metavar="SECONDS",
        help="known receiver latency (s, positive when the position is reported late): "
        f"each reading takes the track's position at its time + SECONDS; 0 turns it off{default}",
    )
    parser.add_argument(
        "--lag-distance",
        type=number_or_text,
        default=None,
        metavar="METRES",
        help="the latency as a distance along track (m, positive when the position is reported "
        "late), for distance-triggered files without time; 0 turns it off"
        + ("; default: estimated when the survey has no time stamps" if estimated else ""),
    )


def _sensor_offset_option(p):
    """--sensor-offset CHANNEL=FWD,LEFT (or SENSOR=), repeatable (sensor_offset_table)."""
    p.add_argument(
        "--sensor-offset",
        action="append",
        default=None,
        metavar="CHANNEL=FWD,LEFT",
        help="where the channel's sensor (or a towed array's sensor: 1=0,0.6) sits from the "
        "antenna's ground point: metres forward along the heading and to the left (e.g. "
        "EM61=0.5,0); repeat for each",
    )


def _job_options(p):
    """Options of the whole job (channels, heights, field, grid): process and report share them."""
    p.add_argument(
        "--emi-channel",
        default=None,
        metavar="C",
        help="EMI channel (mV); several time gates of one sensor as a range Ch1..Ch4 or a "
        "list Ch1,Ch2,Ch3,Ch4 (one position per target, m1 and m2 per gate)",
    )
    p.add_argument("--mag-channel", default=None, metavar="C", help="total-field channel (nT)")
    for flag, default, metavar, text in (
        ("--emi-height", 0.4, "M", "EMI sensor height above the ground (m, default 0.4)"),
        ("--mag-height", 0.3, "M", "magnetometer height above the ground (m, default 0.3)"),
        ("--field-inclination", None, "DEG", "Earth's field inclination (degrees, positive down)"),
        ("--field-declination", None, "DEG", "Earth's field declination (degrees east of north)"),
        ("--spacing", 0.1, "M", "grid cell size (m, default 0.1)"),
    ):
        p.add_argument(flag, type=float, default=default, metavar=metavar, help=text)


def _layer_option(p):
    """--layer: the point layer of a GeoPackage holding several."""
    p.add_argument(
        "--layer",
        default=None,
        metavar="NAME",
        help="point layer to read from a GeoPackage holding several",
    )


def _column_options(p):
    """--easting-col and friends: name the input column of each role."""
    for role in ROLES:
        p.add_argument(
            f"--{role.replace('_', '-')}-col",  # --fix-quality-col
            dest=f"{role}_col",
            default=None,
            metavar="C",
            help=f"input column holding {role}",
        )


def _nonnegative_float(text):
    value = float(text)
    if not value >= 0:
        raise argparse.ArgumentTypeError(f"must be a number >= 0, got {text}")
    return value


def _check_new_output(path, overwrite, *inputs):
    from .io import check_output

    return check_output(path, overwrite=overwrite, inputs=inputs)


def _cmd_simulate(args):
    from .io import write_csv_tables
    from .simulation import simulate

    out = _check_new_output(args.out, args.overwrite)
    truth_path = out.with_name(f"{out.stem}_truth{out.suffix}")
    _check_new_output(truth_path, args.overwrite)
    sim = simulate(args.name, sigma2=args.sigma2, rho=args.rho, seed=args.seed)
    write_csv_tables([(sim.data, out), (sim.truth, truth_path)], overwrite=args.overwrite)
    print(f"wrote {len(sim.data)} fixes to {out} (truth in {truth_path})")
    return 0


def _roles_and_tilt(survey, correction):
    """Summary-line text: which input column filled which role, and where the tilt came from."""
    roles = ", ".join(f"{role}={name}" for role, name in survey.roles.items()) or "(none)"
    params = correction.parameters
    source = params.get("tilt_source")
    if source == "attitude":
        tilt = "tilt from the attitude columns"
    elif source == "terrain model":
        tilt = "tilt from the terrain model (roll and pitch)"
    elif source == "elevation profile":
        tilt = "tilt from the elevation profile (pitch; roll not applied)"
    else:
        tilt = f"tilt not corrected ({params.get('tilt_reason', 'no tilt correction ran')})"
    if params.get("antenna_height_source") == "estimated":
        low, high = params["antenna_height_interval_m"]
        tilt += (
            f"; mast height {params['antenna_height']:.2f} m (estimated, {low:.2f} to {high:.2f} m)"
        )
    return f"roles: {roles}; {tilt}"


def _latency_text(correction):
    """Summary-line text for a latency applied (empty when none was)."""
    params = correction.parameters
    source = params.get("latency_source")
    if source == "estimated" and params.get("latency_s") is None:
        low, high = params["latency_distance_interval_m"]
        return (
            f"; positions shifted {params['latency_distance_m']:.3f} m along track "
            f"(estimated, {low:.3f} to {high:.3f} m)"
        )
    if source == "estimated":
        low, high = params["latency_interval_s"]
        return (
            f"; positions re-timed by a latency of {params['latency_s']:.3f} s "
            f"(estimated, {low:.3f} to {high:.3f} s)"
        )
    if source != "given":
        return ""
    if params.get("latency_distance_m") is not None:
        return f"; positions shifted {params['latency_distance_m']:g} m along track (given)"
    return f"; positions re-timed by a latency of {params['latency_s']:g} s (given)"


def _fix_weights_text(correction):
    """Summary-line text for the fix-quality weights (empty when the survey gives no quality)."""
    params = correction.parameters
    types = ", ".join(f"{name} {count}" for name, count in params.get("fix_types", {}).items())
    if params.get("fix_weights", "none") != "none":
        low, high = params["fix_weight_range"]
        kinds = f"; {types}" if types else ""
        return (
            f"; fixes weighted by {params['fix_weights']} (noise x{low:.3g} to x{high:.3g}{kinds})"
        )
    if types:
        return f"; fixes not weighted ({params.get('fix_weights_reason', 'no weighting')}: {types})"
    return ""


def _cmd_correct(args):
    from .io import write_geopackage
    from .positioning import correct

    options = _correct_options(args)
    check_correct_options(**options)
    check_positions_options(args.positions, args.survey, args.lag, args.lag_distance)
    separation = check_sensor_separation(args.sensor_separation)
    check_geopackage_output(args.out, overwrite=args.overwrite)
    _check_new_output(
        args.out, args.overwrite, args.survey, *[args.positions] * bool(args.positions)
    )
    survey, placed = read_input(args, args.survey)
    if placed:  # the lag was applied in matching the readings to the log
        options["lag"] = None if args.lag is None else 0.0
    gradient = apply_sensor_separation(survey, separation)
    check_correct_options(survey, **options)
    check_layer_columns(survey, FIXES_COLUMNS)
    correction = correct(survey, **options)
    lag_applied_in_matching(correction.parameters, args.lag if placed else None)
    out = write_geopackage(
        args.out,
        survey,
        correction,
        overwrite=args.overwrite,
        parameters={"command": "correct", "crs": survey.crs.to_string(), **placed, **gradient},
    )
    print(
        f"{survey.source}: {len(survey)} rows, {survey.n_fixes} with a fix, "
        f"corrected with {correction.method}; {_roles_and_tilt(survey, correction)}"
        f"{_latency_text(correction)}{_fix_weights_text(correction)}; wrote {out}"
    )
    return 0


def _cmd_process(args):
    from .io import write_geopackage
    from .workflow import process_survey

    # one file, or one stream (a pipe as /dev/stdin, a character device), is one survey
    named = Path(args.survey[0])
    single = len(args.survey) == 1 and (
        named.is_file() or named.is_fifo() or named.is_char_device()
    )
    # a campaign without a channel corrects positions only
    check_process_options(
        require_channel=single,
        path=args.survey[0] if single else None,
        **_process_options(args),
    )
    if args.positions is not None and not single:
        raise SurveyError(
            "--positions gives the positions of one survey file, and several were named",
            fix="process each sensor file with its own GNSS log",
        )
    separation = check_sensor_separation(args.sensor_separation)
    swept = coverage_options(args)
    if not single:
        if separation is not None:
            raise ValueRangeError(
                "--sensor-separation (sensor_separation) applies to one survey file, "
                "not to a campaign",
                fix="process the two-sensor file on its own with --sensor-separation",
            )
        return cmd_campaign(args, _process_options(args), swept)
    # several EMI gates: the first is gridded (the others are fitted)
    first = emi_gates(args.emi_channel, args.gate_times)[0][:1]
    channels = [c for c in (*first, args.mag_channel) if c is not None]
    check_positions_options(args.positions, args.survey[0], args.lag, args.lag_distance)
    check_geopackage_output(args.out, channels, overwrite=args.overwrite, diglist=True)
    source = args.survey[0]
    _check_new_output(args.out, args.overwrite, source, *([args.positions] * bool(args.positions)))
    qc_settings = qc_settings_from(args)  # a bad settings file stops the run before any work
    survey, placed = read_input(args, source)
    gradient = apply_sensor_separation(survey, separation)
    check_layer_columns(survey, FIXES_COLUMNS)
    options = _process_options(args)
    if placed and args.lag is not None:  # applied in matching the readings to the log
        options["lag"] = 0.0
    # checked here too, so that a bad option is refused before the progress bar is drawn
    check_process_options(survey, **options)
    where = {"workers": args.workers, "scheduler": args.scheduler}  # of the anomaly groups
    result = process_survey(
        survey, **options, **swept, **where, qc_settings=qc_settings, progress=_progress_printer()
    )
    result.parameters.update(placed)
    for params in (result.parameters, result.correction.parameters):
        lag_applied_in_matching(params, args.lag if placed else None)
    out = write_geopackage(
        args.out,
        survey,
        result.correction,
        result.grids,
        result.fits,
        anomalies=result.anomalies,
        overwrite=args.overwrite,
        parameters={"command": "process", **result.parameters, **gradient},
        qc=result.qc,
        coverage_gaps=result.coverage.gaps,
        targets=result.targets,  # and <stem>_diglist.csv beside, placed with the GeoPackage
    )
    print(
        f"{survey.source}: {len(survey)} rows, corrected with {result.correction.method}; "
        f"{_roles_and_tilt(survey, result.correction)}{_latency_text(result.correction)}; "
        f"{len(result.anomalies)} anomalies, {len(result.fits)} dipole fits; "
        f"{coverage_text(result.parameters)}; {len(result.targets)} targets; wrote {out}"
    )
    summary, failures = qc_summary(result.qc)  # a QC fail is no error: the exit status stays 0
    print(summary)
    for line in failures:
        print(line, file=sys.stderr)
    return 0


def _correct_options(args):
    return {
        "method": args.method,
        "order": args.order,
        "window": args.window,
        "antenna_height": args.antenna_height,
        "antenna_offset": args.antenna_offset,
        "lag": args.lag,
        "lag_distance": args.lag_distance,
        "wheelbase": args.wheelbase,
        "track_width": args.track_width,
    }


def _process_options(args):
    return {
        "emi_channel": args.emi_channel,
        "emi_height": args.emi_height,
        "mag_channel": args.mag_channel,
        "mag_height": args.mag_height,
        "field_inclination": args.field_inclination,
        "field_declination": args.field_declination,
        "spacing": args.spacing,
        "method": args.method,
        "antenna_height": args.antenna_height,
        "antenna_offset": args.antenna_offset,
        "lag": args.lag,
        "lag_distance": args.lag_distance,
        "wheelbase": args.wheelbase,
        "track_width": args.track_width,
        "sensor_offsets": args.sensor_offset,
        "gate_times": args.gate_times,
    }


def _progress_printer():
    """Progress of long work on stderr via tqdm (silent with TQDM_DISABLE=1)."""
    from ._progress import as_progress

    return as_progress(True, desc="cartgps", leave=False)


def _cmd_report(args):
    from .workflow import run_report

    params = {
        "crs": args.crs,
        "method": args.method,
        "emi_channel": args.emi_channel,
        "emi_height": args.emi_height,
        "mag_channel": args.mag_channel,
        "mag_height": args.mag_height,
        "field_inclination": args.field_inclination,
        "field_declination": args.field_declination,
        "antenna_height": args.antenna_height,
        "spacing": args.spacing,
        "lag": args.lag,
        "lag_distance": args.lag_distance,
        # the deliverables' options as process takes them (checked before the kernel)
        "qc_settings": args.qc_settings,
        **coverage_options(args),
    }
    # refused before the survey is read (run_report checks the rest before its kernel)
    check_report_options(**params)
    # a channel not named is guessed by the report from the channel names, not left out
    params = {k: v for k, v in params.items() if not (k.endswith("_channel") and v is None)}
    html = run_report(args.survey, args.out, kernel_name=args.kernel, **params)
    print(f"report: {html}")
    return 0


def _cmd_study(args):
    import pandas as pd

    from . import studies

    out = _check_new_output(args.out, args.overwrite)
    stem, folder = out.stem, out.parent
    sidecars = {
        "gps-filters": [f"{stem}_by_measurement.csv", f"{stem}_best_order.csv"],
        "motion": [f"{stem}_realizations.csv"],
        "dipole-sensitivity": [],
    }[args.name]
    for name in sidecars:
        _check_new_output(folder / name, args.overwrite)
    if args.name == "gps-filters":
        study = studies.gps_filter_study(
            realizations=args.realizations, seed=args.seed, scheduler=args.scheduler
        )
        findings = studies.check_report_findings(study)
        report = findings[["finding", "holds"]]
    elif args.name == "motion":
        study = studies.motion_study(
            realizations=args.realizations, seed=args.seed, scheduler=args.scheduler
        )
        report = study.crossover()
    else:
        study = studies.dipole_sensitivity(
            realizations=args.realizations, seed=args.seed, scheduler=args.scheduler
        )
        report = study.table.pivot_table(
            index=["model", "simulation", "parameter"], columns="variance", values="rms_error"
        ).reset_index()
    written = study.to_csv(out, overwrite=args.overwrite)
    with pd.option_context("display.width", 120, "display.max_columns", 20):
        print(report.to_string(index=False))
    print("wrote " + ", ".join(str(p) for p in written))
    return 0


def build_parser():
    """The argument parser of the ``cartgps`` command."""
    from .positioning import METHODS, WINDOWS

    parser = argparse.ArgumentParser(
        prog="cartgps",
        description="GPS error correction, gridding and dipole fitting for cart-borne UXO surveys.",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    from .simulation import SIMULATIONS

    p = sub.add_parser("simulate", help="write one of the report's simulated surveys as CSV")
    p.add_argument(
        "name", choices=SIMULATIONS, metavar="NAME", help=f"one of: {', '.join(SIMULATIONS)}"
    )
    p.add_argument(
        "--sigma2",
        type=_nonnegative_float,
        default=None,
        help="GPS error variance per axis (m², or unit² for idealized paths)",
    )
    p.add_argument("--rho", type=float, default=0.0, help="easting-northing error correlation r")
    p.add_argument("--seed", type=int, default=0, help="random seed")
    p.add_argument("--out", required=True, help="output CSV; the truth goes beside it")
    p.add_argument("--overwrite", action="store_true", help="replace existing outputs")
    p.set_defaults(func=_cmd_simulate)

    p = sub.add_parser("correct", help="correct a survey's positions and write a GeoPackage")
    p.add_argument(
        "survey", help="survey file (CSV, Geosoft XYZ, NMEA, Geonics R31/R61, magnetometer, GPKG)"
    )
    p.add_argument("--method", choices=METHODS, default="auto", help="correction method")
    p.add_argument("--order", type=int, default=None, help="filter order k (default 6)")
    p.add_argument("--window", choices=WINDOWS, default="rectangular", help="low-pass window")
    p.add_argument(
        "--crs", default=None, help="CRS of the output (and of projected input), e.g. EPSG:32616"
    )
    _tilt_options(p)
    _lag_options(p)
    add_positions_option(p)
    add_sensor_separation_option(p)
    _column_options(p)
    _layer_option(p)
    p.add_argument("--out", required=True, help="output GeoPackage (.gpkg)")
    p.add_argument("--overwrite", action="store_true", help="replace an existing output")
    p.set_defaults(func=_cmd_correct)

    p = sub.add_parser(
        "process", help="correct, grid, pick anomalies, fit dipoles and write one GeoPackage"
    )
    p.add_argument(
        "survey",
        nargs="+",
        help="survey file; several files, a folder or a glob make a campaign (--out a folder)",
    )
    _job_options(p)
    p.add_argument(
        "--gate-times",
        default=None,
        metavar="US,US,...",
        help="times (µs) of the EMI gates of --emi-channel Ch1..Ch4 or Ch1,Ch2,...; "
        "default: the EM61-MK2's 216,366,660,1266 for gates numbered 1 to 4",
    )
    p.add_argument("--method", choices=METHODS, default="auto", help="correction method")
    p.add_argument("--crs", default=None, help="CRS of the output, e.g. EPSG:32616")
    p.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="a dask.distributed cluster (tcp://HOST:PORT): one survey's anomaly groups, or a "
        "campaign's surveys, are processed there; default: this machine's cores",
    )
    p.add_argument("--workers", type=int, metavar="N", help="groups fitted at once (all cores)")
    _tilt_options(p)
    _lag_options(p, estimated=True)
    add_positions_option(p)
    _sensor_offset_option(p)
    add_sensor_separation_option(p)
    add_qc_option(p)
    add_coverage_options(p)
    _column_options(p)
    _layer_option(p)
    p.add_argument(
        "--out",
        required=True,
        help="output GeoPackage (.gpkg); for a campaign, a folder for one GeoPackage per survey "
        "and the campaign index",
    )
    p.add_argument("--overwrite", action="store_true", help="replace an existing output")
    p.set_defaults(func=_cmd_process)

    p = sub.add_parser("report", help="run the survey report notebook (papermill) into a folder")
    p.add_argument("survey", help="survey file")
    p.add_argument("--out", required=True, help="output folder for the report and its files")
    p.add_argument("--crs", default=None, help="CRS of the output, e.g. EPSG:32616")
    p.add_argument("--method", choices=METHODS, default="auto", help="correction method")
    _job_options(p)
    p.add_argument(
        "--antenna-height",
        type=float,
        default=None,
        metavar="M",
        help="GPS antenna height above the ground point along the mast (m, 0 to 5)",
    )
    _lag_options(p, estimated=True)
    add_qc_option(p)
    add_coverage_options(p)
    p.add_argument("--kernel", default="python3", help="Jupyter kernel name (default python3)")
    p.set_defaults(func=_cmd_report)

    p = sub.add_parser("study", help="run one of the report's Monte Carlo studies")
    p.add_argument("name", choices=STUDIES, metavar="STUDY", help=f"one of: {', '.join(STUDIES)}")
    p.add_argument("--realizations", type=_positive_int, default=100)
    p.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDRESS",
        help="run the tasks on a dask.distributed cluster (tcp://HOST:PORT); "
        "default: Dask's local scheduler on this machine's cores",
    )
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", required=True, help="output CSV (tidy table)")
    p.add_argument("--overwrite", action="store_true", help="replace existing outputs")
    p.set_defaults(func=_cmd_study)
    return parser


class _StderrLine:
    """``sys.stderr`` that knows whether its last line was left open.

    tqdm redraws its bar with carriage returns and, into a pipe or a log file, never ends
    the line; a message written then would be glued to the bar.
    """

    def __init__(self, stream):
        self._stream = stream
        self._last = "\n"

    def write(self, text):
        if text:
            self._last = text[-1]
        return self._stream.write(text)

    def end_line(self):
        """Start a new line unless at the start of one (a terminal's cleared bar counts)."""
        done = "\n\r" if self._stream.isatty() else "\n"
        if self._last not in done:
            self.write("\n")

    def __getattr__(self, name):
        return getattr(self._stream, name)


def _say(stderr, text):
    stderr.end_line()
    print(text, file=stderr, flush=True)


def main(argv=None):
    """Run the ``cartgps`` command; returns the exit status.

    0 on success, 2 on bad input or an output folder that cannot take the output
    (one message on stderr, no traceback, nothing written), 130 on Ctrl-C.
    """
    from .io import user_path

    stderr = sys.stderr = _StderrLine(sys.stderr)
    command = "cartgps"
    try:
        parser = build_parser()
        args = parser.parse_args(argv)
        command = f"cartgps {args.command}"
        return args.func(args)
    except KeyboardInterrupt:
        _say(stderr, f"{command}: interrupted")  # the writers removed their partial files
        return 130
    except SurveyError as err:
        _say(stderr, f"{command}: error: {err}")
        return 2
    except OSError as err:
        # Unreadable input or unwritable output: the user's to fix, not a bug.
        name = getattr(err, "filename", None)
        where = f"{user_path(name)}: " if name else ""
        _say(stderr, f"{command}: error: {where}{err.strerror or err}. Fix: check that path.")
        return 2
    finally:
        sys.stderr = stderr._stream


if __name__ == "__main__":
    sys.exit(main())
