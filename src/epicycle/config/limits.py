"""The ceilings on what one call may ask of the machine, in one place.

Every command estimates what it needs (memory, disk, cases, Monte Carlo trials) before anything
runs, and a request above a ceiling is refused with a :class:`~epicycle.errors.ResourceError` that
states the estimate, the ceiling and a way out:

=========================  ==============  ======================================================
ceiling                    value           what it bounds
=========================  ==============  ======================================================
``MEMORY_LIMIT_BYTES``     4 GB            memory one simulation or study holds (the
                                           environment variable ``EPICYCLE_MEMORY_LIMIT_GB``
                                           overrides it); a run held in memory needs about
                                           0.8 kB per sample with 3 planets (about 490 s at
                                           10 kHz), saved as JSON 10 kB more
``MAX_SAMPLES``            200 000 000     samples of one run, streamed or not
``MAX_SWEEP_CASES``        100 000         cases of one sweep (the product of its axes, times
                                           ``sampling.n``), counted before any case is built
``MAX_SIGNAL_BYTES``       50 GB           full signals a sweep writes (``record.signals``)
``MAX_HARMONICS``          100             mesh harmonics of a resonance (Campbell) map
``MAX_REALIZATIONS``       10 000          noise realizations of a study, and Monte Carlo
                                           records of a diagnosis threshold
``MAX_STUDY_SIZES``        50              defect sizes per type of a detectability study
``MAX_STUDY_RUNS``         2 000           simulations of one detectability study
``MAX_STUDY_TRIALS``       1 000 000       noisy records it scores (simulations × SNRs ×
                                           realizations)
=========================  ==============  ======================================================

A simulation written to ``.parquet`` or ``.csv`` by :func:`epicycle.simulate_to_file` streams: it
holds two integration segments and one row group of ``STREAM_ROW_GROUP_BYTES`` of channels at a
time, whatever the duration. ``epicycle simulate --out`` streams runs of more than
``STREAM_ABOVE_SAMPLES`` samples and writes shorter ones from memory (the same file, bit for bit;
a run held in memory is about 15 % faster: no spill file, one pass).

Examples
--------
>>> gigabytes(3.5e9)
'3.5 GB'
"""

from __future__ import annotations

import math
import os

from epicycle.errors import ResourceError

MEMORY_LIMIT_BYTES = 4_000_000_000
MEMORY_LIMIT_VARIABLE = "EPICYCLE_MEMORY_LIMIT_GB"
MAX_SAMPLES = 200_000_000
MAX_SWEEP_CASES = 100_000
MAX_SIGNAL_BYTES = 50_000_000_000
MAX_HARMONICS = 100
MAX_REALIZATIONS = 10_000
MAX_STUDY_SIZES = 50
MAX_STUDY_RUNS = 2_000
MAX_STUDY_TRIALS = 1_000_000
STREAM_ROW_GROUP_BYTES = 32 * 2**20
STREAM_ABOVE_SAMPLES = 500_000  # 50 s at 10 kHz: about 0.4 GB held in memory


def memory_limit() -> int:
    """The memory ceiling, bytes: ``EPICYCLE_MEMORY_LIMIT_GB`` (GB, 10⁹ B) when set, else
    :data:`MEMORY_LIMIT_BYTES`.

    Raises
    ------
    ResourceError
        The variable is set to something other than a positive number of GB.
    """
    text = os.environ.get(MEMORY_LIMIT_VARIABLE)
    if text is None or not text.strip():
        return MEMORY_LIMIT_BYTES
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value > 0):
        raise ResourceError(f"{MEMORY_LIMIT_VARIABLE}={text!r}: expected a positive number of GB")
    return int(value * 1e9)


def gigabytes(n_bytes: float) -> str:
    """A byte count as short text in GB (10⁹ B), or MB below 1 GB."""
    if n_bytes >= 1e9:
        return f"{n_bytes / 1e9:.3g} GB"
    return f"{n_bytes / 1e6:.3g} MB"


def check_memory(estimate: float, what: str, way_out: str, parameter: str | None = None) -> None:
    """Refuse ``what`` when its estimated memory exceeds :func:`memory_limit`.

    Raises
    ------
    ResourceError
        ``"{what} needs about X GB of memory, more than the Y GB limit (…): {way_out}"``.
    """
    limit = memory_limit()
    if estimate > limit:
        raise ResourceError(
            f"{what} needs about {gigabytes(estimate)} of memory, more than the {gigabytes(limit)} "
            f"limit (epicycle.config.limits; {MEMORY_LIMIT_VARIABLE} changes it): {way_out}",
            parameter=parameter,
        )
