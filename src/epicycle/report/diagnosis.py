"""The HTML report of one diagnosis (:class:`epicycle.diagnosis.DiagnosisResult`): the verdict,
what the tool could not judge and why, the evidence (each location's statistic against its
threshold, the spectra with the fault families marked), the severity with its intervals, the
indicators and the settings."""

from __future__ import annotations

import math

import numpy as np

from epicycle.diagnosis.lines import LOCATIONS
from epicycle.diagnosis.planets import SAMPLES_PER_TOOTH
from epicycle.diagnosis.result import NOT_APPLICABLE, DiagnosisResult
from epicycle.diagnosis.severity import MAX_CRACK_LOSS
from epicycle.plotting import literal as plain
from epicycle.plotting import new_figure
from epicycle.report.page import Page, bullet_list, figure, notice, number, table


def withheld(res: DiagnosisResult) -> list[str]:
    """What the diagnosis did not judge, or judged only in part, each with its reason."""
    if res.status == NOT_APPLICABLE:
        return [
            f"Nothing was diagnosed — not applicable: {res.not_applicable_reason}.",
            "No statistic, threshold, location, planet or severity is given: the record does not fit "
            "the configuration, so any number computed from it would describe another machine.",
        ]
    items = []
    if not res.detected:
        items.append(
            "Location, planet and severity: not judged, since no location's statistic exceeds its "
            f"threshold at the false-alarm rate {100 * res.settings.false_alarm_rate:g} %."
        )
    else:
        if res.planet is None and res.location == "planet":
            items.append(f"Planet: not named — {res.planet_reason}.")
        if res.severity is None:
            why = res.severity_note or "not sized (no severity model applies to this record)"
            items.append(f"Severity: {why}.")
        if res.crack_equivalent is not None and res.crack_equivalent[0] >= MAX_CRACK_LOSS:
            items.append(f"Root crack: {res.crack_text}.")
    if res.speed_source.startswith("tacholess"):
        items.append(
            f"Speed: no tacho or speed channel; the carrier speed {res.carrier_hz:.5g} Hz was estimated "
            f"from the record ({res.speed_source})."
        )
    for channel, values in res.indicators.items():
        missing = [k for k, v in values.items() if isinstance(v, float) and math.isnan(v)]
        if missing:
            items.append(f"Indicators of {channel} not computed for this record: {', '.join(missing)}.")
    return items


def _verdict(res: DiagnosisResult) -> str:
    far = f"false-alarm rate {100 * res.settings.false_alarm_rate:g} %"
    if res.status == NOT_APPLICABLE:
        return notice("withheld", "not applicable", f"not diagnosed: {res.not_applicable_reason}")
    if res.detected:
        planet = f", planet {res.planet}" if res.planet else ""
        return notice("alarm", "defect detected", f"on the {res.location}{planet} ({far})")
    return notice("ok", "no defect detected", f"no location's statistic exceeds its threshold ({far})")


def ratio_figure(res: DiagnosisResult):
    """Each location's statistic over its threshold (whole family and own lines), the threshold
    at 1."""
    fig = new_figure(7.5, 2.8)
    ax = fig.subplots()
    x = np.arange(len(LOCATIONS))
    whole = [res.statistics[loc] / res.thresholds[loc] for loc in LOCATIONS]
    own = [res.location_ratios.get(loc, math.nan) for loc in LOCATIONS]
    ax.bar(x - 0.2, whole, 0.4, label="whole family: T / threshold", color="0.45")
    ax.bar(x + 0.2, own, 0.4, label="own lines: T / threshold", color="tab:blue")
    ax.axhline(1.0, color="tab:red", lw=1.2, label="threshold")
    ax.set_xticks(x, LOCATIONS)
    if max([*whole, 1.0]) > 20:
        ax.set_yscale("log")
    ax.set_ylabel("statistic / threshold")
    ax.legend(fontsize=7)
    ax.grid(True, axis="y", alpha=0.3)
    fig.tight_layout()
    return fig


def spectrum_figure(res: DiagnosisResult):
    """Each analysed channel's PSD with each location's family lines marked (the located one
    drawn solid)."""
    rows = len(res.spectrum)
    fig = new_figure(10, 2.8 * rows)
    axes = fig.subplots(rows, 1, squeeze=False)[:, 0]
    for ax, (name, (f, p)) in zip(axes, res.spectrum.items(), strict=True):
        ax.semilogy(f, np.maximum(p, 1e-300), color="0.25", lw=0.6)
        for i, loc in enumerate(LOCATIONS):
            style = "-" if loc == res.location else ":"
            for j, line in enumerate(res.families.get(loc, [])):
                ax.axvline(line, color=f"C{i}", ls=style, lw=0.8, alpha=0.7, label=loc if j == 0 else None)
        lines = [x for family in res.families.values() for x in family]
        if lines:
            top = min(1.15 * max(lines), float(np.max(f)))
            ax.set_xlim(0.0, top)
            shown = p[(f <= top) & (p > 0)]
            if shown.size:
                ax.set_ylim(0.3 * float(np.percentile(shown, 0.5)), 3.0 * float(np.max(shown)))
        ax.set_ylabel(f"{plain(name)} PSD")
        ax.legend(fontsize=7, loc="upper right")
    axes[-1].set_xlabel("frequency (Hz)")
    fig.tight_layout()
    return fig


def planet_figure(res: DiagnosisResult):
    """Each planet's windowed vibration average over one turn (ring transducer): the planet with
    the defect shows its impact."""
    fig = new_figure(10, 2.8)
    ax = fig.subplots()
    for n, avg in res.planet_averages.items():
        ax.plot(np.arange(avg.size) / SAMPLES_PER_TOOTH, avg, lw=0.8, label=f"planet {n}")
    ax.set_xlabel("planet rotation relative to the carrier (teeth)")
    ax.set_ylabel("windowed average (N)")
    ax.legend(fontsize=7)
    fig.tight_layout()
    return fig


def _evidence(page: Page, res: DiagnosisResult) -> None:
    page.heading("Evidence: statistics against thresholds")
    rows, classes = [], []
    for loc in LOCATIONS:
        t, thr = res.statistics[loc], res.thresholds[loc]
        rows.append([loc, t, thr, t / thr, res.location_ratios.get(loc, math.nan)])
        classes.append("alarm" if t > thr else "")
    page.add(
        table(
            ["location", "statistic T", "threshold", "T / threshold", "own lines: T / threshold"],
            rows,
            classes,
        )
    )
    page.paragraph(
        "Detection uses each location's whole family of lines; the location is the largest ratio over "
        "the lines no other location's impacts can reach (own lines). The thresholds are calibrated "
        f"for a false-alarm rate of {100 * res.settings.false_alarm_rate:g} % per record."
    )
    page.add(figure(ratio_figure(res), "statistic over threshold per location (red line: threshold)"))
    if res.spectrum:
        page.heading("Evidence: spectra with the fault families marked")
        page.add(
            figure(
                spectrum_figure(res),
                "PSD of each analysed channel; dotted: each location's "
                "family lines, solid: the located one's",
            )
        )
    if res.planet_averages:
        page.heading("Evidence: each planet's vibration average")
        page.add(
            figure(
                planet_figure(res), f"windowed average of the ring transducer per planet; {res.planet_reason}"
            )
        )


def _severity(page: Page, res: DiagnosisResult) -> None:
    if not res.detected:
        return
    page.heading("Size and intervals")
    rows = [["planet", str(res.planet) if res.planet else "not named", res.planet_reason]]
    if res.severity is not None and res.severity_interval is not None:
        lo, hi = res.severity_interval
        rows.append(["severity", number(res.severity), f"95 % interval {number(lo)} – {number(hi)}"])
        rows.append(["what the severity is", "", res.severity_kind])
    if res.severity_noise_interval is not None:
        lo, hi = res.severity_noise_interval
        rows.append(["from the record's noise alone", "", f"95 % interval {number(lo)} – {number(hi)}"])
    if res.te_area_text:
        rows.append(["transmission-error area per engagement", "", res.te_area_text])
    if res.crack_text:
        rows.append(["if it is a root crack", "", res.crack_text])
    page.add(table(["quantity", "value", "statement"], rows))


def diagnosis_html(res: DiagnosisResult, title: str | None = None) -> str:
    """The whole report of ``res`` as one self-contained HTML document."""
    speed = (
        ""
        if res.carrier_hz is None or math.isnan(res.carrier_hz)
        else (f"carrier {res.carrier_hz:.5g} Hz ({res.speed_source}){res.speed_text}")
    )
    page = Page(
        title or f"Diagnosis of {res.source}", meta=f"record {res.source}" + (f" · {speed}" if speed else "")
    )
    page.add(f'<div class="verdict">{_verdict(res)}</div>')
    page.heading("What the tool could not judge, and why")
    items = withheld(res)
    page.add(bullet_list(items, "withheld") if items else "<p>Nothing was withheld.</p>")
    if res.status != NOT_APPLICABLE:
        _evidence(page, res)
        _severity(page, res)
        if res.indicators:
            page.heading("Indicators")
            for channel, values in res.indicators.items():
                page.heading(channel, 3)
                page.add(table(["indicator", "value"], [[k, v] for k, v in values.items()]))
    page.heading("Settings")
    page.add(
        table(
            ["setting", "value"],
            [[k, v if v is not None else "—"] for k, v in res.settings.as_dict().items()],
        )
    )
    return page.html()
