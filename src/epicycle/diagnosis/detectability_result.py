"""The detectability study's result: ROC data, AUCs and detection limits, its tables and figures.

Keys of every per-case mapping: ``"loc/type"`` (e.g. ``"sun/spall"``) for records at constant
speed, ``"loc/type@v"`` (e.g. ``"sun/spall@0.08"``) for records whose speed set point (or input
torque) swings by ±v within the record (:func:`case_key`, :func:`split_key`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

from epicycle.io import atomic_write
from epicycle.plotting import new_figure, save_figure
from epicycle.results import Result, to_float

INDICATORS = ("family statistic", "THD % (MATLAB thd)", "ripple std/mean", "kurtosis")
TYPES = {"spall": ("depth, m", (2e-7, 2e-5)), "crack": ("stiffness loss", (0.01, 0.6))}


def case_key(location: str, kind: str, variation: float = 0.0) -> str:
    """The key of one case: ``"loc/type"`` at constant speed, ``"loc/type@v"`` with a swing ±v.

    Examples
    --------
    >>> case_key("sun", "spall"), case_key("ring", "crack", 0.08)
    ('sun/spall', 'ring/crack@0.08')
    """
    return f"{location}/{kind}" if variation == 0 else f"{location}/{kind}@{variation:g}"


def split_key(key: str) -> tuple[str, str, float]:
    """(location, type, variation) of a :func:`case_key`.

    Examples
    --------
    >>> split_key("planet/spall@0.2"), split_key("sun/crack")
    (('planet', 'spall', 0.2), ('sun', 'crack', 0.0))
    """
    base, _, var = key.partition("@")
    loc, kind = base.split("/")
    return loc, kind, float(var) if var else 0.0


def _limit_text(value: float | None, first: float) -> str:
    if value is None:
        return "not within grid"
    return f"≤ {value:.3g}" if value == first else f"{value:.3g}"


@dataclass(frozen=True, eq=False)
class DetectabilityResult(Result):
    """ROC data, AUCs and detection limits of every (location, type, speed variation, size, SNR,
    indicator).

    Keys: the case (:func:`case_key`: ``"sun/spall"``, ``"sun/spall@0.08"``), then the SNR as text
    (``"20.0"``), then the indicator. ``limits`` holds None where no size of the grid reaches 90 %.
    ``roc`` holds, per case, the ROC curves (false-alarm rates, detection rates) at the middle size
    and SNR. ``variations`` are the relative swings studied (0.08 for ±8 %), ``speed_swing`` the
    carrier-speed swing measured on each variation's healthy record (half its range over its mean,
    the speed smoothed over a carrier turn, as the diagnosis reports it), ``drive`` what was swung
    (``"set point"`` of a speed-controlled rig or ``"torque"`` of a torque drive) and ``domain``
    where the indicators were computed (``"angle"``: resampled to uniform carrier angle with the
    true carrier angle; ``"time"``: as recorded).
    """

    kind: ClassVar[str] = "detectability"

    preset: str
    snrs: list[float]
    sizes: dict[str, list[float]]
    auc: dict[str, dict[str, dict[str, list[float]]]]  # case -> snr -> indicator -> per size
    pd_at_1pct: dict[str, dict[str, dict[str, list[float]]]]
    limits: dict[str, dict[str, dict[str, float | None]]]  # case -> snr -> indicator -> size
    roc: dict[str, Any] = field(default_factory=dict)
    realizations: int = 0
    duration: float = 0.0
    # "planet/type[@v]" -> snr -> per size: share of realizations in which the ring transducer's
    # windowed averages name the damaged planet (planet 1) — the diagnosis's rule
    planet_named: dict[str, dict[str, list[float]]] = field(default_factory=dict)
    planet_misnamed: dict[str, dict[str, list[float]]] = field(default_factory=dict)  # another planet
    variations: list[float] = field(default_factory=lambda: [0.0])
    speed_swing: dict[str, float] = field(default_factory=dict)  # str(variation) -> measured swing
    drive: str = "set point"
    domain: str = "time"

    # ------------------------------------------------------------------ the Result protocol
    def as_dict(self) -> dict[str, Any]:
        """Every field as plain data."""

        def curves(entry: dict[str, Any]) -> dict[str, Any]:
            return {
                k: ([[float(x) for x in c] for c in v] if k in INDICATORS else float(v))
                for k, v in entry.items()
            }

        roc = {key: curves(entry) for key, entry in self.roc.items()}
        return {
            "preset": self.preset,
            "snr_db": list(self.snrs),
            "sizes": {k: [float(x) for x in v] for k, v in self.sizes.items()},
            "auc": self.auc,
            "detection_probability_at_1pct_far": self.pd_at_1pct,
            "detection_limit_90pct": self.limits,
            "roc": roc,
            "realizations": self.realizations,
            "duration_s": self.duration,
            "planet_named_from_vibration": self.planet_named,
            "planet_misnamed_from_vibration": self.planet_misnamed,
            "speed_variations": [float(v) for v in self.variations],
            "measured_carrier_speed_swing": {k: float(v) for k, v in self.speed_swing.items()},
            "swung": self.drive,
            "domain": self.domain,
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> DetectabilityResult:
        """The result from :meth:`as_dict` data or its JSON (``null`` read back as NaN, except a
        detection limit, where None means "not within the grid"). A file written before the
        speed-variation axis reads as constant speed, time domain."""

        def nested(tree: dict[str, Any], leaf: Callable[[Any], Any]) -> dict[str, Any]:
            return {k: nested(v, leaf) if isinstance(v, dict) else leaf(v) for k, v in tree.items()}

        def floats(values: list[Any]) -> list[float]:
            return [to_float(v) for v in values]

        def curves(entry: dict[str, Any]) -> dict[str, Any]:
            return {
                k: (tuple(floats(c) for c in v) if k in INDICATORS else to_float(v)) for k, v in entry.items()
            }

        roc = {key: curves(entry) for key, entry in data.get("roc", {}).items()}
        return cls(
            preset=data["preset"],
            snrs=floats(data["snr_db"]),
            sizes={k: floats(v) for k, v in data["sizes"].items()},
            auc=nested(data["auc"], floats),
            pd_at_1pct=nested(data["detection_probability_at_1pct_far"], floats),
            limits=nested(data["detection_limit_90pct"], lambda v: None if v is None else float(v)),
            roc=roc,
            realizations=int(data["realizations"]),
            duration=to_float(data["duration_s"]),
            planet_named=nested(data.get("planet_named_from_vibration", {}), floats),
            planet_misnamed=nested(data.get("planet_misnamed_from_vibration", {}), floats),
            variations=floats(data.get("speed_variations", [0.0])),
            speed_swing={k: to_float(v) for k, v in data.get("measured_carrier_speed_swing", {}).items()},
            drive=data.get("swung", "set point"),
            domain=data.get("domain", "time"),
        )

    # ------------------------------------------------------------------ queries
    def cases(self) -> list[str]:
        """The location/type pairs studied (``"sun/spall"``, ...), in the study's order."""
        out: list[str] = []
        for key in self.limits:
            loc, kind, _ = split_key(key)
            if case_key(loc, kind) not in out:
                out.append(case_key(loc, kind))
        return out

    def limit_vs_variation(self, case: str, snr: float, indicator: str) -> list[float | None]:
        """The detection limit of ``case`` (``"sun/spall"``) at ``snr`` for ``indicator``, one per
        entry of ``variations`` (None where no size of the grid reaches 90 %)."""
        loc, kind, _ = split_key(case)
        return [self.limits[case_key(loc, kind, v)][str(float(snr))][indicator] for v in self.variations]

    # ------------------------------------------------------------------ figures
    def plot(self, kind: str = "auc", variation: float | None = None):
        """AUC against size per indicator and SNR (``kind="auc"``), or the ROC curves at the
        middle size and SNR (``kind="roc"``), at the speed ``variation`` (default: the first
        studied); or the detection limit against the speed variation (``kind="speed"``: per
        indicator and SNR, a limit beyond the size grid drawn as a triangle at its top). One axis
        per location/type."""
        if kind not in ("auc", "roc", "speed"):
            raise ValueError(f"plot kind must be 'auc', 'roc' or 'speed' (got {kind!r})")
        if kind == "speed":
            return self._plot_speed()
        v = self.variations[0] if variation is None else float(variation)
        keys = [k for k in (self.auc if kind == "auc" else self.roc) if split_key(k)[2] == v]
        fig = new_figure(3.2 * max(len(keys), 1), 3.4)
        axes = fig.subplots(1, max(len(keys), 1), squeeze=False, sharey=True)
        for ax, key in zip(axes[0], keys, strict=False):
            title = key if v == 0 else f"{split_key(key)[0]}/{split_key(key)[1]}, speed ±{100 * v:g} %"
            if kind == "auc":
                for j, snr in enumerate(self.snrs):
                    for i, ind in enumerate(INDICATORS):
                        ax.semilogx(
                            self.sizes[split_key(key)[1]],
                            self.auc[key][str(snr)][ind],
                            color=f"C{i}",
                            ls=("-", "--", ":")[j % 3],
                            lw=1,
                            label=f"{ind}, {snr:g} dB" if key == keys[0] else None,
                        )
                ax.set_title(title, fontsize=8)
                ax.set_xlabel(TYPES[split_key(key)[1]][0], fontsize=8)
                ax.grid(True, alpha=0.3)
            else:
                for i, ind in enumerate(INDICATORS):
                    fpr, tpr = self.roc[key][ind]
                    ax.plot(fpr, tpr, color=f"C{i}", lw=1, label=ind if key == keys[0] else None)
                ax.plot([0, 1], [0, 1], color="0.7", lw=0.5)
                ax.set_title(f"{title}: {self.roc[key]['size']:.3g}, {self.roc[key]['snr']:g} dB", fontsize=8)
                ax.set_xlabel("false-alarm rate", fontsize=8)
        axes[0, 0].set_ylabel("AUC" if kind == "auc" else "detection rate")
        if keys:
            fig.legend(fontsize=6, loc="lower center", ncol=4)
        fig.tight_layout(rect=(0, 0.18 if kind == "auc" else 0.12, 1, 1))
        return fig

    def _plot_speed(self):
        cases = self.cases()
        fig = new_figure(3.2 * max(len(cases), 1), 3.6)
        axes = fig.subplots(1, max(len(cases), 1), squeeze=False)
        x = [100 * v for v in self.variations]
        for ax, case in zip(axes[0], cases, strict=False):
            sizes = self.sizes[split_key(case)[1]]
            for j, snr in enumerate(self.snrs):
                for i, ind in enumerate(INDICATORS):
                    lim = self.limit_vs_variation(case, snr, ind)
                    ys = [float("nan") if v is None else v for v in lim]
                    style = dict(color=f"C{i}", ls=("-", "--", ":")[j % 3], lw=1)
                    ax.semilogy(
                        x,
                        ys,
                        marker="o",
                        ms=3,
                        label=f"{ind}, {snr:g} dB" if case == cases[0] else None,
                        **style,
                    )
                    out = [xv for xv, v in zip(x, lim, strict=True) if v is None]
                    top = sizes[-1] * 1.1**i  # one above the other: which indicators missed
                    ax.plot(out, [top] * len(out), ls="none", marker="^", ms=5, color=f"C{i}")
            ax.set_title(f"{case} (▲: beyond {sizes[-1]:.3g})", fontsize=8)
            ax.set_xlabel(f"{self.drive} swing, ± %", fontsize=8)
            ax.set_ylabel(f"detection limit, {TYPES[split_key(case)[1]][0]}", fontsize=8)
            ax.set_ylim(sizes[0] / 1.5, sizes[-1] * 1.8)
            ax.grid(True, alpha=0.3)
        if cases:
            fig.legend(fontsize=6, loc="lower center", ncol=4)
        fig.tight_layout(rect=(0, 0.2, 1, 1))
        return fig

    # ------------------------------------------------------------------ reports
    def table_markdown(self) -> str:
        """The detection limits (with their speed variation) and with planet defects the
        planet-naming shares, as Markdown tables."""
        head = ["location / type", "speed swing", "SNR dB", *[f"limit: {i}" for i in INDICATORS]]
        lines = ["| " + " | ".join(head) + " |", "|" + "|".join("---" for _ in head) + "|"]
        for case in self.cases():
            loc, kind = split_key(case)[:2]
            unit, first = TYPES[kind][0], self.sizes[kind][0]
            for snr in self.snrs:
                for v in self.variations:
                    by_ind = self.limits.get(case_key(loc, kind, v), {}).get(str(float(snr)))
                    if by_ind is None:
                        continue
                    cells = [_limit_text(by_ind[ind], first) for ind in INDICATORS]
                    lines.append(
                        f"| {case} ({unit}) | {self._swing_text(v)} | {snr:g} | " + " | ".join(cells) + " |"
                    )
        for key, by_snr in self.planet_named.items():
            sizes = self.sizes[split_key(key)[1]]
            v = split_key(key)[2]
            name = "planet named from vibration" + (f", {self._swing_text(v)}" if v else "")
            head = [name, "SNR dB", *[f"{x:.3g}" for x in sizes]]
            lines += ["", "| " + " | ".join(head) + " |", "|" + "|".join("---" for _ in head) + "|"]
            for snr, shares in by_snr.items():
                wrong = self.planet_misnamed.get(key, {}).get(snr, [0.0] * len(shares))
                cells = [
                    f"{100 * s:.0f} %" + (f" ({100 * w:.0f} % wrong)" if w else "")
                    for s, w in zip(shares, wrong, strict=True)
                ]
                lines.append(f"| {key} | {snr} | " + " | ".join(cells) + " |")
        return "\n".join(lines)

    def _swing_text(self, v: float) -> str:
        """``"±8 %"`` for a set-point swing; ``"torque ±15 % (speed ±7.6 %)"`` for a torque drive."""
        measured = self.speed_swing.get(str(float(v)))
        if self.drive == "torque" and v:
            return f"torque ±{100 * v:g} %" + (
                f" (speed ±{100 * measured:.2g} %)" if measured is not None else ""
            )
        return f"±{100 * v:g} %"

    def to_markdown(self, figures: tuple[str, ...] = ()) -> str:
        """The study's report in Markdown, linking the image files ``figures``."""
        swings = ""
        if list(self.variations) != [0.0]:
            rows = [
                f"| ±{100 * v:g} % | {100 * self.speed_swing.get(str(float(v)), float('nan')):.2f} % |"
                for v in self.variations
            ]
            swings = (
                f"Speed variation: the {self.drive} swings by ±v within each record (two sines at "
                "0.03–0.1 Hz, the same shape for every v), healthy and defective records alike; "
                + (
                    "the records are analysed in the carrier-angle domain (resampled to uniform "
                    "carrier angle with the true carrier angle, a tacho). "
                    if self.domain == "angle"
                    else "the records are analysed in the time domain, as recorded. "
                )
                + "Measured carrier-speed swing (half its range over its mean, on the healthy "
                "record):\n\n| swing of the "
                + self.drive
                + " | carrier speed |\n|---|---|\n"
                + "\n".join(rows)
                + "\n\n"
            )
        return (
            f"# Detectability study — preset `{self.preset}`\n\n"
            f"{self.realizations} noise realizations per case, records of {self.duration:g} s. "
            "Detection limit: smallest size detected with probability ≥ 90 % at a 1 % false-alarm "
            "rate (threshold = 99th percentile on healthy records), interpolated on log size. "
            "SNR: current ripple RMS over noise RMS (vibration: its RMS over the noise's). The "
            "planet tables give the share of realizations in which the ring transducer names the "
            "damaged planet.\n\n"
            + swings
            + self.table_markdown()
            + "\n\n"
            + "\n".join(f"![{Path(name).stem}]({name})" for name in figures)
            + "\n"
        )

    #: The files :meth:`write_report` writes into its folder.
    REPORT_FILES: ClassVar[tuple[str, ...]] = (
        "detectability.json",
        "auc_vs_size.png",
        "roc.png",
        "limit_vs_speed.png",
        "detectability.md",
    )

    def write_report(self, out_dir: str | Path) -> dict[str, Path]:
        """Write the study into the folder ``out_dir``: ``detectability.json`` (:meth:`save`),
        ``auc_vs_size.png`` and ``roc.png`` (at the first variation), with several variations
        ``limit_vs_speed.png``, and the report ``detectability.md``; returns the paths (keys
        ``json``, ``auc``, ``roc``, ``speed`` with several variations, ``report``)."""
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        paths = {
            "json": self.save(out / "detectability.json"),
            "auc": save_figure(self.plot("auc"), out / "auc_vs_size.png", dpi=110),
            "roc": save_figure(self.plot("roc"), out / "roc.png", dpi=110),
        }
        if len(self.variations) > 1:
            paths["speed"] = save_figure(self.plot("speed"), out / "limit_vs_speed.png", dpi=110)
        figures = tuple(paths[k].name for k in ("auc", "roc", "speed") if k in paths)
        text = self.to_markdown(figures)
        paths["report"] = atomic_write(out / "detectability.md", lambda t: t.write_text(text, "utf-8"))
        return paths
