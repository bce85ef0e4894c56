"""Commands of the diagnosis: diagnose a record, the detectability study."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table

from epicycle.cli.common import (
    JsonOpt,
    PresetOpt,
    SetOpt,
    fmt,
    load,
    out,
    output_file,
    output_folder,
    positive,
)

#: What a Markdown report may be called.
REPORT_SUFFIXES = (".md", ".markdown", ".txt")


# ---------------------------------------------------------------------------- diagnose
def refuse(signal_file: Path, reason: str, name: str, report: Path | None) -> None:
    """The one-line refusal of a record the diagnosis cannot judge with config ``name``."""
    from epicycle.diagnosis.applicability import HIDDEN_BY_NOISE
    from epicycle.errors import DataError

    written = f" (the report {report} says why)" if report is not None else ""
    verdict = "cannot be judged with" if HIDDEN_BY_NOISE in reason else "does not fit"
    raise DataError(f"{signal_file}: {reason}; this record {verdict} config {name}{written}")


def diagnose_cmd(
    signal_file: Annotated[Path, typer.Argument(help="record: .csv, .parquet, .mat, .tdms or a result")],
    config: Annotated[Path | None, typer.Option("--config", "-c", help="gearbox configuration TOML")] = None,
    preset: PresetOpt = None,
    set_: SetOpt = None,
    baseline: Annotated[
        list[Path] | None,
        typer.Option(
            help="healthy record of the same machine (repeat for several): the null distribution "
            "comes from those in the record's operating cell"
        ),
    ] = None,
    baseline_bins: Annotated[
        int, typer.Option(help="bins per operating axis (mean speed, mean load) over the baselines")
    ] = 1,
    channels: Annotated[
        str,
        typer.Option(help="comma-separated channels: currents, and 'vibration' to name the planet"),
    ] = "",
    fs: Annotated[float | None, typer.Option(help="sample rate, Hz, if the file has no time")] = None,
    time_column: Annotated[str, typer.Option(help="time column, s")] = "time",
    angle_column: Annotated[str | None, typer.Option(help="carrier angle channel, rad")] = None,
    tacho_column: Annotated[str | None, typer.Option(help="tacho pulse channel")] = None,
    pulses_per_rev: Annotated[int, typer.Option(min=1, help="tacho pulses per carrier revolution")] = 1,
    speed_column: Annotated[str | None, typer.Option(help="carrier speed channel, rad/s")] = None,
    far: Annotated[float, typer.Option(help="false-alarm rate of the detection")] = 0.01,
    planet1_angle: Annotated[
        float | None,
        typer.Option(
            help="recorded carrier angle (deg) at which planet 1 is at the reference (default 0 for an "
            "angle channel or a once-per-revolution tacho; a speed channel's or a multi-pulse tacho's "
            "angle has no fixed zero: without it no planet is named)"
        ),
    ] = None,
    out_path: Annotated[Path | None, typer.Option("--out", "-o", help="Markdown report (.md)")] = None,
    png: Annotated[
        Path | None, typer.Option(help="spectra with the fault families: .png, .svg, .pdf or .jpg")
    ] = None,
    report: Annotated[
        Path | None,
        typer.Option(
            help="self-contained HTML report (.html), written also for a record that does not fit the "
            "configuration (it says why; the command still exits with status 2)"
        ),
    ] = None,
    as_json: JsonOpt = False,
) -> None:
    """Detect, locate and size a gear defect from machine currents."""
    from epicycle.diagnosis import DiagnosisSettings, diagnose
    from epicycle.errors import ConfigError
    from epicycle.io import FIGURE_FORMATS, atomic_write, read_recording
    from epicycle.plotting import save_figure

    output_file(out_path, "--out", REPORT_SUFFIXES)
    output_file(png, "--png", FIGURE_FORMATS)
    output_file(report, "--report", (".html", ".htm"))
    if not 0 < far < 0.5:
        raise ConfigError(f"--far must lie in (0, 0.5) (got {far})")
    if baseline_bins < 1:
        raise ConfigError(f"--baseline-bins must be ≥ 1 (got {baseline_bins})")
    settings = DiagnosisSettings(false_alarm_rate=far, planet1_angle_deg=planet1_angle)
    if config is None and preset is None:
        raise ConfigError("diagnose needs the gearbox's configuration: give --config FILE or --preset NAME")
    cfg = load(config, preset, set_)
    names = [c.strip() for c in channels.split(",") if c.strip()] or None
    kw = dict(
        channels=names,
        time_column=time_column,
        fs=fs,
        angle_column=angle_column,
        tacho_column=tacho_column,
        pulses_per_revolution=pulses_per_rev,
        speed_column=speed_column,
    )
    rec = read_recording(signal_file, **kw)
    bases = [read_recording(b, **kw) for b in baseline or []]
    one = bases[0] if len(bases) == 1 else None  # one baseline: its lines also leave the families
    res = diagnose(rec, cfg, one, settings=settings, baselines=bases, baseline_bins=baseline_bins)
    if report is not None:
        from epicycle.report import write_report

        write_report(res, report)
    if res.status == "not applicable":
        refuse(signal_file, res.not_applicable_reason, cfg.name or str(config or preset), report)
    if out_path is not None:
        atomic_write(out_path, lambda tmp: tmp.write_text(res.to_markdown(), "utf-8"))
    if png is not None:
        save_figure(res.plot(), png)
    if as_json:
        sys.stdout.write(res.to_json() + "\n")
        return
    verdict = f"DEFECT on the {res.location}" if res.detected else "no defect detected"
    out.print(
        f"{signal_file}: {verdict} (false-alarm rate {100 * far:g} %, carrier {res.carrier_hz:.5g} Hz "
        f"from the {res.speed_source}{res.speed_text})"
    )
    t = Table()
    for col in ("location", "statistic", "threshold", "ratio", "own lines ratio"):
        t.add_column(col, justify="left" if col == "location" else "right")
    for loc, v in res.statistics.items():
        own = res.location_ratios.get(loc, float("nan"))
        t.add_row(loc, fmt(v), fmt(res.thresholds[loc]), fmt(v / res.thresholds[loc], 3), fmt(own, 3))
    out.print(t)
    out.print(f"null: {res.null_source}")
    if res.detected:
        out.print(f"planet: {res.planet or '—'} ({res.planet_reason})")
        if res.severity is not None:
            lo, hi = res.severity_interval
            out.print(f"severity ({res.severity_kind}): {res.severity:.3g} [{lo:.3g}, {hi:.3g}]")
        if res.severity_note:
            out.print(f"severity: {res.severity_note}")
        if res.te_area_text:
            out.print(f"TE area per engagement (shape-independent): {res.te_area_text}")
        if res.crack_text:
            out.print(f"if it is a root crack: {res.crack_text}")
    for path in (out_path, report):
        if path is not None:
            out.print(f"wrote {path}")


def study_detectability(
    preset: Annotated[str, typer.Option("--preset", "-p", help="bundled preset")] = "paper",
    out_dir: Annotated[Path, typer.Option("--out", "-o", help="folder for the table and figures")] = Path(
        "out/detectability"
    ),
    realizations: Annotated[int, typer.Option(help="noise realizations per case")] = 40,
    sizes: Annotated[int, typer.Option(help="defect sizes per type")] = 5,
    snr: Annotated[str, typer.Option(help="comma-separated SNRs, dB")] = "10,20,30",
    types: Annotated[str, typer.Option(help="defect types: spall,crack")] = "spall,crack",
    locations: Annotated[str, typer.Option(help="defect locations: sun,planet,ring")] = "sun,planet,ring",
    speed_variation: Annotated[
        list[str] | None,
        typer.Option(
            "--speed-variation",
            metavar="V[,V...]",
            help="relative swing of the speed set point (a torque drive: of the torque) within each "
            "record, e.g. 0,0.02,0.08,0.2 (comma-separated or repeated; default 0: constant speed)",
        ),
    ] = None,
    domain: Annotated[
        str, typer.Option(help="angle (resampled with the true carrier angle) or time")
    ] = "angle",
    duration: Annotated[
        float | None, typer.Option(help="record length, s (default: 20 periods of the slowest defect line)")
    ] = None,
    seed: Annotated[int, typer.Option(help="seed of the noise and of the swing's shape")] = 0,
    as_json: JsonOpt = False,
    bearing: Annotated[
        str | None,
        typer.Option(help="a bearing (planet_1 … , sun, carrier): spalls in the housing acceleration "
                     "of the planar model instead, at one --snr (default 20; needs --config with "
                     "the bearing's geometry)"),
    ] = None,
    config: Annotated[
        Path | None, typer.Option("--config", "-c", help="--bearing: configuration TOML")
    ] = None,
    set_: SetOpt = None,
    elements: Annotated[str, typer.Option(help="--bearing: outer,inner,roller")] = "outer,inner,roller",
    widths: Annotated[str, typer.Option(help="--bearing: spall widths, mm")] = "0.02,0.05,0.1,0.2",
    torque: Annotated[float, typer.Option(help="--bearing: input torque, N·m")] = 50.0,
) -> None:
    """ROC/AUC of the current indicators against defect size, SNR and speed variation, and
    detection limits; with --bearing, the spall width each bearing element is found at."""
    if bearing is not None:
        from epicycle.cli.bearing_study import bearing_study

        bearing_study(bearing, config, None if config else preset, set_, out_dir, elements=elements,
                      widths=widths, snr=snr if snr != "10,20,30" else "20", realizations=realizations,
                      duration=duration, torque=torque, seed=seed, as_json=as_json)
        return
    from epicycle.diagnosis.detectability import TYPES, check_axes, check_snrs, detectability
    from epicycle.diagnosis.detectability_result import DetectabilityResult
    from epicycle.diagnosis.lines import LOCATIONS
    from epicycle.errors import ConfigError

    output_folder(out_dir, files=DetectabilityResult.REPORT_FILES)
    try:
        snrs = check_snrs(tuple(float(x) for x in snr.split(",")))
    except ValueError:  # not numbers, or (ConfigError) not distinct finite ones
        raise ConfigError(f"--snr {snr!r}: expected distinct finite numbers in dB, e.g. 10,20,30") from None
    kinds = tuple(t.strip() for t in types.split(",") if t.strip())
    bad = [k for k in kinds if k not in TYPES]
    if bad or not kinds:
        raise ConfigError(f"--types: unknown type {bad[0] if bad else types!r} (spall, crack)")
    locs = tuple(t.strip() for t in locations.split(",") if t.strip())
    bad = [k for k in locs if k not in LOCATIONS]
    if bad or not locs:
        raise ConfigError(
            f"--locations: unknown location {bad[0] if bad else locations!r} (sun, planet, ring)"
        )
    texts = [x.strip() for item in speed_variation or ["0"] for x in item.split(",") if x.strip()]
    try:
        variations = tuple(float(x) for x in texts)
    except ValueError:
        raise ConfigError(
            f"--speed-variation {','.join(texts)!r}: expected fractions, e.g. 0,0.02,0.08,0.2 (0.08 for ±8 %)"
        ) from None
    check_axes(variations, domain)
    if not 10 <= realizations <= 1000:  # each indicator holds realizations × spectrum bins
        raise ConfigError(f"--realizations must be in [10, 1000] (got {realizations})")
    if not 2 <= sizes <= 50:
        raise ConfigError(f"--sizes must be in [2, 50] (got {sizes})")
    positive(duration, "--duration", " s")
    if seed < 0:
        raise ConfigError(f"--seed must be ≥ 0 (got {seed})")
    load(None, preset, None)  # validates the preset name with the usual message
    res = detectability(
        preset,
        snrs,
        sizes,
        kinds,
        locs,
        realizations=realizations,
        duration=duration,
        seed=seed,
        speed_variations=variations,
        domain=domain,
    )
    paths = res.write_report(out_dir)
    if as_json:
        sys.stdout.write(res.to_json() + "\n")
        return
    out.print(res.table_markdown())
    out.print(f"wrote {paths['report']}")
