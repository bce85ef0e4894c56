"""Commands on one configuration: config show/presets, info, simulate, plot, modes."""

from __future__ import annotations

import math
import sys
import warnings
from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table

from epicycle.cli.common import (
    ConfigArg,
    JsonOpt,
    PresetOpt,
    SetOpt,
    err,
    fmt,
    load,
    out,
    output_file,
    positive,
    progress_callback,
    write_run_summary,
)
from epicycle.results import dumps


# ---------------------------------------------------------------------------- config
def config_show(config: ConfigArg = None, preset: PresetOpt = None, set_: SetOpt = None) -> None:
    """Print the complete configuration as TOML (loads back to the same object)."""
    cfg = load(config, preset, set_)
    sys.stdout.write(cfg.to_toml())


def config_presets() -> None:
    """List the bundled presets."""
    from epicycle.config import PRESETS, load_preset

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for name in PRESETS:
            out.print(f"{name:15s} {load_preset(name).description}")


# ---------------------------------------------------------------------------- info
def info(
    config: ConfigArg = None, preset: PresetOpt = None, set_: SetOpt = None, as_json: JsonOpt = False
) -> None:
    """Kinematics: speed and torque ratios, member speeds, mesh and defect frequencies."""
    from epicycle.dynamics.nominal import report

    cfg = load(config, preset, set_)
    rep = report(cfg)
    bearings = bearing_rows(cfg, rep)
    if as_json:
        data = {**rep.as_dict(), "bearings": {k: v.as_dict() for k, v in bearings.items()}}
        sys.stdout.write(dumps(data) + "\n")
        return
    zs, zp, zr = rep.teeth
    t = Table(title=f"{cfg.name or 'configuration'}: Z_s/Z_p/Z_r = {zs}/{zp}/{zr}, N = {rep.n_planets}")
    t.add_column("quantity")
    t.add_column("value", justify="right")
    t.add_column("unit")
    rows = [
        ("speed ratio 1 + Z_r/Z_s", rep.tooth_ratio, "—"),
        ("model speed ratio ω_s/ω_c", rep.model_ratio, "—"),
        ("torque ratio T_c/T_s (loss-free)", rep.torque_ratio, "—"),
        (f"input member ({rep.drive}) speed", rep.input_speed, "rad/s"),
        ("sun speed", rep.sun_speed, "rad/s"),
        ("carrier speed", rep.carrier_speed, "rad/s"),
        ("planet speed (absolute)", rep.planet_speed, "rad/s"),
        ("planet speed relative to carrier", rep.planet_speed_relative, "rad/s"),
    ]
    for name, val, unit in rows:
        t.add_row(name, fmt(val), unit)
    for name, val in rep.frequencies_hz.items():
        t.add_row(f"f {name.replace('_', ' ')}", fmt(val), "Hz")
    t.add_row("mesh harmonics reaching sun/carrier", ", ".join(map(str, rep.rotational_harmonics)), "of 1–6")
    if cfg.model.dof == "planar":
        from epicycle.gears.kinematics import translational_harmonics

        lateral = translational_harmonics(cfg.gear_set.sun_teeth, cfg.gear_set.n_planets)
        shown = ", ".join(map(str, lateral)) or "—"
        t.add_row("mesh harmonics reaching translational modes", shown, "of 1–6")
    t.add_row("fixed-transducer line near f_mesh", f"{rep.fixed_transducer_order}", "× f_c")
    out.print(t)
    if rep.families:
        ft = Table(title="defect signatures: f_d, its harmonics, sidebands l·f_mesh + k·f_d (k = −3…3)")
        for col in (
            "location",
            "f_d (Hz)",
            "2·f_d, 3·f_d (Hz)",
            "around f_mesh (Hz)",
            "around 2·f_mesh (Hz)",
        ):
            ft.add_column(col)
        for loc, fam in rep.families.items():
            ft.add_row(
                loc,
                fmt(fam["frequency_hz"]),
                ", ".join(fmt(f) for f in fam["harmonics_hz"][1:]),
                ", ".join(fmt(f, 4) for f in fam["sidebands_hz"]["1"]),
                ", ".join(fmt(f, 4) for f in fam["sidebands_hz"]["2"]),
            )
        out.print(ft)
    if bearings:
        bt = Table(title="bearing frequencies, Hz (planet bearing: relative to the carrier, carried at f_c)")
        for col in ("bearing", "f_r", "BPFO", "BPFI", "BSF", "2·BSF", "FTF"):
            bt.add_column(col, justify="right" if col != "bearing" else "left")
        for name, b in bearings.items():
            values = (b.relative_hz, b.bpfo, b.bpfi, b.bsf, b.roller_defect, b.ftf)
            bt.add_row(name, *(fmt(v) for v in values))
        out.print(bt)
    for note in rep.notes:
        out.print(f"note: {note}")
    if cfg.bearing_geometry is not None and not bearings:
        out.print("note: bearing frequencies need a nominal speed")


def bearing_rows(cfg, rep) -> dict:
    """Characteristic frequencies of the configured bearings at the report's speeds (none without a
    speed or without ``[bearing_geometry]``)."""
    from epicycle.config.bearing_geometry import bearing_frequencies_at

    speeds = (rep.sun_speed, rep.carrier_speed, rep.planet_speed)
    if cfg.bearing_geometry is None or None in speeds:
        return {}
    return bearing_frequencies_at(cfg.bearing_geometry, *speeds)


def simulate(
    config: ConfigArg = None,
    preset: PresetOpt = None,
    set_: SetOpt = None,
    duration: Annotated[float, typer.Option(help="model time, s")] = 1.0,
    fs: Annotated[float, typer.Option(help="output sample rate, Hz")] = 10_000.0,
    out_path: Annotated[
        Path | None, typer.Option("--out", "-o", help="write .parquet, .csv or .json")
    ] = None,
    start: Annotated[float | None, typer.Option(help="summary window start, s")] = None,
    as_json: JsonOpt = False,
) -> None:
    """Simulate and summarise; optionally save all channels (.parquet and .csv runs of more than
    500 000 samples are streamed to disk in bounded memory). A planar configuration (model.dof =
    "planar") runs the planar response at its nominal speed under motor.torque (held in memory)."""
    from epicycle.config import limits
    from epicycle.errors import ConfigError
    from epicycle.io import TABLE_SUFFIXES

    output_file(out_path, "--out", (*TABLE_SUFFIXES, ".json"))
    positive(duration, "--duration", " s")
    positive(fs, "--fs", " Hz")
    if start is not None and not 0 <= start < duration:
        raise ConfigError(f"--start {start}: the window must start in [0, {duration:g}) s (--duration)")
    cfg = load(config, preset, set_)
    # the model's modules (numba, the kernel) only once the options are known to be good
    from epicycle.dynamics.simulation import check_run
    from epicycle.dynamics.simulation import simulate as run
    from epicycle.dynamics.stream import simulate_to_file
    if cfg.model.dof == "planar":  # the planar response (cli/planar_simulate.py)
        from epicycle.cli.planar_simulate import simulate_planar_command

        return simulate_planar_command(cfg, duration, fs, out_path, start, as_json)
    suffix = None if out_path is None else out_path.suffix.lower()
    streamed = suffix in TABLE_SUFFIXES and round(duration * fs) > limits.STREAM_ABOVE_SAMPLES
    check_run(cfg, duration, fs, suffix if streamed or suffix == ".json" else None)  # before running
    cb, close = progress_callback(not as_json and err.is_terminal)
    try:
        if streamed:
            res = simulate_to_file(cfg, duration, fs, out_path, start=start, progress=cb)
        else:
            res = run(cfg, duration, fs, progress=cb)
    finally:
        close()
    if streamed:
        summary = res.summary
    else:
        if out_path is not None:
            res.save(out_path)
        summary = res.summary(start=start)
    if as_json:
        write_run_summary(summary, out_path)
        return
    _print_summary(cfg, res, summary, out_path)


def _print_summary(cfg, res, summary, out_path) -> None:
    lo, hi = summary["window_s"]
    t = Table(
        title=f"{cfg.name or 'simulation'}: {lo:.4g}–{hi:.4g} s"
        + (" — paper_literal (not physically consistent)" if cfg.model.paper_literal else "")
    )
    for col in ("channel", "mean", "rms", "peak-to-peak"):
        t.add_column(col, justify="left" if col == "channel" else "right")
    keys = [
        "motor_voltage",
        "motor_current",
        "motor_torque",
        "sun_speed",
        "carrier_speed",
        "planet_speed_1",
        "generator_voltage",
        "generator_current",
        "generator_torque",
        "sun_mesh_force_1",
        "ring_mesh_force_1",
        "transmission_error",
    ]
    turbine = ("wind_speed", "rotor_speed", "pitch_angle", "aero_torque", "lss_torque", "generator_power")
    turbine += ("hss_torque",)  # with a compliant high-speed shaft
    keys += [k for k in turbine if k in summary["channels"]]  # a wind turbine's
    for k in keys:
        s = summary["channels"][k]
        t.add_row(k, fmt(s["mean"]), fmt(s["rms"]), fmt(s["peak_to_peak"]))
    out.print(t)
    e = res.energy
    out.print(
        f"energy: input {e.input_work:.6g} J, stored change {e.stored_energy_change:.6g} J, "
        f"residual {e.residual:.3g} J ({e.relative_residual:.2e} of input)"
    )
    s = res.solver
    out.print(
        f"solver: {s['backend']} {s['method']} rtol={s['rtol']:g}, {s['steps']} steps, "
        f"{s['wall_time_s']:.2f} s wall"
    )
    if out_path is not None:
        out.print(f"wrote {out_path}")


# ---------------------------------------------------------------------------- plot
SIM_CHANNELS = "sun_speed,motor_current,generator_current"


def plot(
    run_file: Annotated[
        Path, typer.Argument(help="a result or a measured record (.csv, .parquet, .mat, .tdms)")
    ],
    channels: Annotated[
        str | None, typer.Option(help=f"comma-separated channel names (a result: {SIM_CHANNELS})")
    ] = None,
    out_path: Annotated[
        Path, typer.Option("--out", "-o", help="figure file: .png, .svg, .pdf or .jpg")
    ] = Path("plot.png"),
    kind: Annotated[
        str, typer.Option(help="time, spectrum, order, envelope, spectrogram, cepstrum or tsa")
    ] = "time",
    start: Annotated[float | None, typer.Option(help="window start, s")] = None,
    stop: Annotated[float | None, typer.Option(help="window end, s")] = None,
    fmax: Annotated[float | None, typer.Option(help="spectrum upper limit, Hz")] = None,
    fs: Annotated[
        float | None, typer.Option(help="sample rate of a record without a time column, Hz")
    ] = None,
    time_column: Annotated[str | None, typer.Option(help="time column of a measured record")] = None,
    shaft_hz: Annotated[float | None, typer.Option(help="reference shaft speed, Hz (constant)")] = None,
    tacho_column: Annotated[
        str | None, typer.Option(help="tacho pulse channel of the reference shaft")
    ] = None,
    pulses_per_rev: Annotated[int, typer.Option(help="tacho pulses per revolution")] = 1,
    speed_column: Annotated[str | None, typer.Option(help="reference shaft speed channel, rad/s")] = None,
    gear: Annotated[
        list[int] | None,
        typer.Option(help="tooth count, twice for a parallel pair (the reference shaft's first)"),
    ] = None,
    config: Annotated[
        Path | None, typer.Option("--config", "-c", help="planetary stage TOML (carrier = reference shaft)")
    ] = None,
    preset: PresetOpt = None,
    band: Annotated[str | None, typer.Option(help="envelope demodulation band LO:HI, Hz")] = None,
    max_order: Annotated[float | None, typer.Option(help="highest order of order/tsa plots")] = None,
) -> None:
    """Plot a saved simulation (time, spectrum) or a measured record (every kind; the shaft orders
    and fault frequencies marked from --shaft-hz or a tacho/speed column with --gear or a planetary
    --config/--preset)."""
    from epicycle.cli.records import RECORD_ONLY_KINDS, is_epicycle_result, plot_record
    from epicycle.errors import ConfigError, DataError
    from epicycle.io import FIGURE_FORMATS
    from epicycle.plotting import RECORD_KINDS

    output_file(out_path, "--out", FIGURE_FORMATS)
    positive(fmax, "--fmax", " Hz")
    positive(fs, "--fs", " Hz")
    positive(shaft_hz, "--shaft-hz", " Hz")
    positive(max_order, "--max-order")
    if kind not in RECORD_KINDS:
        raise DataError(f"--kind must be one of {', '.join(RECORD_KINDS)} (got {kind!r})")
    if pulses_per_rev < 1:
        raise ConfigError(f"--pulses-per-rev must be ≥ 1 (got {pulses_per_rev})")
    names = None if channels is None else [c.strip() for c in channels.split(",") if c.strip()]
    if names == []:
        raise DataError(f"--channels {channels!r}: name at least one channel")
    record_opts = dict(
        fs=fs, time_column=time_column, shaft_hz=shaft_hz, tacho_column=tacho_column,
        speed_column=speed_column, gear=gear, band=_band(band), max_order=max_order,
    )  # fmt: skip
    measured = any(v is not None for v in record_opts.values()) or config is not None or preset is not None
    if measured or kind in RECORD_ONLY_KINDS or not is_epicycle_result(run_file):
        cfg = load(config, preset, None) if config is not None or preset is not None else None
        plot_record(
            run_file,
            {**record_opts, "channels": names, "kind": kind, "start": start, "stop": stop, "fmax": fmax,
             "pulses_per_rev": pulses_per_rev, "config": cfg, "out": out_path},
        )  # fmt: skip
        return
    from epicycle.dynamics.result import SimulationResult

    res = SimulationResult.load(run_file)
    if names is None and res.solver.get("model") == "planar":  # dynamics/planar_simulation.py
        names = [*res.config.housing.channels, "sun_x", "ring_mesh_force_1"]
    names = names or SIM_CHANNELS.split(",")
    missing = [c for c in names if c not in res.channels]
    if missing:
        raise DataError(f"{run_file}: no channel {missing[0]!r}")
    from epicycle.plotting import save_figure

    try:
        fig = res.plot(names, kind=kind, start=start, stop=stop, fmax=fmax)
    except DataError as e:  # a window the record does not hold: name the record
        raise DataError(f"{run_file}: {e}", parameter=e.parameter) from None
    save_figure(fig, out_path)
    out.print(f"wrote {out_path}")


def _band(text: str | None) -> tuple[float, float] | None:
    from epicycle.errors import ConfigError

    if text is None:
        return None
    try:
        lo, hi = (float(x) for x in text.split(":"))
    except ValueError:
        raise ConfigError(f"--band {text!r}: expected LO:HI in Hz, e.g. 2000:6000") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and 0 <= lo < hi):
        raise ConfigError(f"--band {text!r}: needs 0 ≤ LO < HI (Hz)")
    return lo, hi


# ---------------------------------------------------------------------------- modes
def _speed_range(text: str) -> tuple[float, float]:
    from epicycle.errors import ConfigError

    try:
        lo, hi = (float(x) for x in text.split(":"))
    except ValueError:
        raise ConfigError(f"--speed-range {text!r}: expected A:B in rpm, e.g. 0:1500") from None
    if not (0 <= lo < hi) or not all(map(math.isfinite, (lo, hi))):
        raise ConfigError(f"--speed-range {text!r}: needs 0 ≤ A < B")
    return lo, hi


def modes_cmd(
    config: ConfigArg = None,
    preset: PresetOpt = None,
    set_: SetOpt = None,
    campbell: Annotated[bool, typer.Option("--campbell", help="resonance map over --speed-range")] = False,
    speed_range: Annotated[str, typer.Option(help="input speed range A:B, rpm")] = "",
    harmonics: Annotated[int, typer.Option(help="mesh harmonics in the resonance map")] = 6,
    sensitivity: Annotated[bool, typer.Option("--sensitivity", help="df/dp of every mode")] = False,
    out_path: Annotated[
        Path | None,
        typer.Option("--out", "-o", help="figure (.png, .svg, .pdf, .jpg): Campbell diagram, or mode shapes"),
    ] = None,
    as_json: JsonOpt = False,
) -> None:
    """Natural frequencies and modes (linearised, mean mesh stiffness); resonance map; sensitivities."""
    from epicycle.dynamics.modal import check_campbell, modes
    from epicycle.errors import ConfigError
    from epicycle.io import FIGURE_FORMATS
    from epicycle.plotting import save_figure

    output_file(out_path, "--out", FIGURE_FORMATS)
    cfg = load(config, preset, set_)
    if campbell and not speed_range:
        raise ConfigError("--campbell needs --speed-range A:B (rpm of the input member)")
    if speed_range and not campbell:
        raise ConfigError(f"--speed-range {speed_range!r} is the range of the resonance map: add --campbell")
    if harmonics < 1:
        raise ConfigError(f"--harmonics must be ≥ 1 (got {harmonics})")
    # checked before the modes are computed
    rpm = check_campbell(_speed_range(speed_range), harmonics) if campbell else None
    if cfg.model.dof == "planar":
        if sensitivity:
            raise ConfigError("--sensitivity is for the torsional model (model.dof = 'torsional')")
        from epicycle.dynamics.planar_modal import planar_modes

        res = planar_modes(cfg)
    else:
        res = modes(cfg)
    data = res.as_dict()
    camp = None
    zones = []
    if rpm is not None:
        camp = res.campbell(rpm, harmonics)
        data["campbell"] = camp.as_dict()
        zones = _parametric(res, camp, rpm, harmonics) if cfg.model.dof == "torsional" else []
        data["campbell"]["parametric"] = zones
    if out_path is not None:
        save_figure(camp.plot() if camp is not None else res.plot(), out_path)
    sens = res.sensitivity() if sensitivity else None
    if sens is not None:
        data["sensitivity"] = sens.as_dict(res.frequencies_hz)
    if as_json:
        sys.stdout.write(dumps(data) + "\n")
        return
    t = Table(title=f"{cfg.name or 'configuration'}: natural frequencies (mean mesh stiffness)")
    for col in ("mode", "f (Hz)", "type", "mult.", "damped f (Hz)", "ζ", "largest strain energy"):
        t.add_column(col, justify="left" if col in ("type", "largest strain energy") else "right")
    for m in res.groups():
        top = sorted(m.strain_energy.items(), key=lambda kv: -kv[1])[:2]
        energy = ", ".join(f"{k} {100 * v:.0f} %" for k, v in top if v > 1e-9) or "—"
        zeta = "—" if m.damping_ratio != m.damping_ratio else fmt(m.damping_ratio, 3)
        t.add_row(
            str(m.group + 1),
            fmt(m.frequency_hz),
            m.type,
            str(m.multiplicity),
            fmt(m.damped_frequency_hz),
            zeta,
            energy,
        )
    out.print(t)
    if sens is not None:
        st = Table(title="relative sensitivity (p/f)·df/dp of each mode group")
        st.add_column("parameter")
        groups = [m for m in res.groups() if m.type != "rigid body"]
        for m in groups:
            st.add_column(f"{fmt(m.frequency_hz, 4)} Hz", justify="right")
        rel = {k: sens.relative(k, res.frequencies_hz) for k in sens.parameters}
        for name, values in rel.items():
            cells = []
            for g in groups:
                members = [m.index for m in res.modes if m.group == g.group]
                cells.append(" / ".join(f"{values[i]:+.3f}" for i in members))
            st.add_row(name, *cells)
        out.print(st)
    if camp is not None:
        ct = Table(
            title=f"resonance crossings {camp.speeds_rpm[0]:g}–{camp.speeds_rpm[-1]:g} rpm "
            f"(harmonics reaching rotational modes: {camp.rotational_harmonics})"
        )
        for col in ("speed (rpm)", "harmonic", "mode f (Hz)", "type", "excited"):
            ct.add_column(col)
        for c in camp.crossings:
            ct.add_row(
                f"{c['speed_rpm']:.5g}",
                str(c["harmonic"]),
                fmt(c["frequency_hz"]),
                c["type"],
                "yes" if c["excited"] else "no (phasing)",
            )
        out.print(ct)
        if zones:
            pt = Table(title="parametric resonances (principal: harmonic l at twice the mode, l·f_m = 2·f_n)")
            for col in ("speed (rpm)", "carrier (rad/s)", "harmonic", "mode f (Hz)", "type", "ζ"):
                pt.add_column(col)
            for z in zones:
                pt.add_row(
                    f"{z['speed_rpm']:.5g}",
                    f"{z['carrier_speed']:.4g}",
                    str(z["harmonic"]),
                    fmt(z["frequency_hz"]),
                    z["type"],
                    fmt(z["damping_ratio"], 3),
                )
            out.print(pt)
        if out_path is not None:
            out.print(f"wrote {out_path}")


def _parametric(res, camp, rpm: tuple[float, float], harmonics: int) -> list[dict]:
    """The principal parametric resonances (:mod:`epicycle.dynamics.parametric`) within the
    resonance map's input speeds, as rows."""
    import dataclasses

    from epicycle.dynamics.parametric import parametric_resonances

    rows = []
    for z in parametric_resonances(res, harmonics):
        speed = z.mesh_hz / camp.mesh_hz_per_rpm
        if rpm[0] <= speed <= rpm[1]:
            rows.append(dataclasses.asdict(z) | {"speed_rpm": speed})
    return rows
