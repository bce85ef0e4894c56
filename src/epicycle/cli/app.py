"""The ``epicycle`` command line: thin, calls the public API, formats the output.

Errors in the input print one line (``error: …``) naming the field or file and exit with status 2;
geometry warnings print one line each (``warning: …``).
"""

from __future__ import annotations

import functools
import logging
import signal
import sys
import threading
import warnings

import typer

from epicycle.cli import diagnosis, fleet, model, report, reproduce, workbench
from epicycle.cli import trend as trend_cli
from epicycle.cli.common import err
from epicycle.errors import EpicycleError, GeometryWarning, SolverError

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    help="Planetary-gear transmission-error simulation for condition monitoring.",
    pretty_exceptions_enable=False,
)


@app.callback()
def _options(
    verbose: bool = typer.Option(False, "--verbose", "-v", help="also show the library's debug messages"),
) -> None:
    if verbose:
        logging.getLogger("epicycle").setLevel(logging.DEBUG)


config_app = typer.Typer(no_args_is_help=True, help="Inspect configurations and presets.")
app.add_typer(config_app, name="config")

app.command("info")(model.info)
app.command("simulate")(model.simulate)
app.command("plot")(model.plot)
app.command("modes")(model.modes_cmd)
app.command("diagnose")(diagnosis.diagnose_cmd)
app.command("indicators")(workbench.indicators_cmd)
app.command("report")(report.report_cmd)
app.command("trend")(trend_cli.trend_cmd)
app.command("zones")(trend_cli.zones_cmd)
config_app.command("show")(model.config_show)
config_app.command("presets")(model.config_presets)

study_app = typer.Typer(no_args_is_help=True, help="Studies over many simulated cases.")
app.add_typer(study_app, name="study")


study_app.command("detectability")(diagnosis.study_detectability)

sweep_app = typer.Typer(no_args_is_help=True, help="Parameter sweeps and Monte Carlo on dask.distributed.")
app.add_typer(sweep_app, name="sweep")
fleet_app = typer.Typer(no_args_is_help=True, help="Fleet diagnosis on dask.distributed.")
app.add_typer(fleet_app, name="fleet")
_SWEEP_COMMANDS = {"run", "status", "collect", "plot", "--help", "-h"}

for name, fn in (
    ("run", fleet.sweep_run),
    ("status", fleet.sweep_status),
    ("collect", fleet.sweep_collect),
    ("plot", fleet.sweep_plot),
):
    sweep_app.command(name)(fn)
fleet_app.command("diagnose")(fleet.fleet_diagnose_cmd)
fleet_app.command("trend")(trend_cli.fleet_trend_cmd)

reproduce_app = typer.Typer(no_args_is_help=True, help="Reproduce published experiments.")
app.add_typer(reproduce_app, name="reproduce")


reproduce_app.command("paper")(reproduce.reproduce_paper_cmd)


def _short_helps(*apps: typer.Typer) -> None:
    """Each command's line in ``--help`` lists: its docstring's first sentence on one line (the
    docstring's own line breaks would otherwise break the line mid-sentence)."""
    for group in apps:
        for info in group.registered_commands:
            if info.short_help is None and info.callback is not None and info.callback.__doc__:
                first = " ".join(info.callback.__doc__.split("\n\n", 1)[0].split())
                info.short_help = first.split(". ", 1)[0].rstrip(".") + "."


_short_helps(app, config_app, study_app, sweep_app, fleet_app, reproduce_app)

# ---------------------------------------------------------------------------- entry point
# the flag that feeds each library parameter an error may name (EpicycleError.parameter)
FLAGS = {
    "overrides": "--set",
    "duration": "--duration",
    "fs": "--fs",
    "start": "--start",
    "workers": "--workers",
    "scheduler": "--scheduler",
    "speed_range": "--speed-range",
    "harmonics": "--harmonics",
    "kind": "--kind",
    "speed_variations": "--speed-variation",
    "domain": "--domain",
    "planet1_angle_deg": "--planet1-angle",
    "false_alarm_rate": "--far",
    "fmax": "--fmax",
    "stop": "--stop",
    "snrs": "--snr",
    "realizations": "--realizations",
    "n_sizes": "--sizes",
    "baseline": "--baseline",
    "thresholds": "--threshold",
    "baseline_records": "--baseline-records",
    "baseline_until": "--baseline-until",
    "bins": "--bins",
    "rule": "--rule",
    "false_alarm": "--false-alarm",
    "min_baseline": "--min-baseline",
    "indicators": "--indicators",
    "zones": "--zones",
}


def normalized(argv: list[str]) -> list[str]:
    """The arguments as the typer app reads them: ``epicycle sweep SPEC.toml …`` is
    ``epicycle sweep run SPEC.toml …``."""
    if len(argv) >= 2 and argv[0] == "sweep" and argv[1] not in _SWEEP_COMMANDS:
        return [argv[0], "run", *argv[1:]]
    return argv


def error_line(e: EpicycleError) -> str:
    """The one line printed for a library error, with the flag that fed the parameter it names."""
    flag = FLAGS.get(e.parameter or "")
    return f"error: {flag}: {e}" if flag else f"error: {e}"


class _StderrHandler(logging.Handler):
    """Library log records as one line each on stderr (``warning: …``), printed as given."""

    def emit(self, record: logging.LogRecord) -> None:
        err.print(f"{record.levelname.lower()}: {record.getMessage()}")


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    err.print(f"warning: {message}")


@functools.cache
def command():
    """The click command of the app, built once per process (typer builds it from the commands'
    signatures on every call of ``app``: 70 ms, most of an in-process call that is refused)."""
    return typer.main.get_command(app)


def _terminated(signum, frame) -> None:
    """SIGTERM (a scheduler or ``kill`` stopping the command) ends it as Ctrl-C does: the same
    clean-up, the same one line, exit 130."""
    raise KeyboardInterrupt


def main(argv: list[str] | None = None) -> int:
    """Run the CLI; returns the exit status (0, 1 for a failure during computation, 2 for bad
    input, 130 when interrupted by SIGINT or SIGTERM). Warnings and library log messages print one
    line each; the process's warning, logging and SIGTERM set-up is restored on return."""
    from typer.exceptions import Abort, Exit, TyperException

    argv = normalized(list(sys.argv[1:] if argv is None else argv))
    on_main_thread = threading.current_thread() is threading.main_thread()
    sigterm = signal.signal(signal.SIGTERM, _terminated) if on_main_thread else None
    logger = logging.getLogger("epicycle")
    handler = _StderrHandler(logging.DEBUG)
    level, propagate = logger.level, logger.propagate
    logger.addHandler(handler)
    logger.setLevel(logging.INFO)
    logger.propagate = False
    try:
        with warnings.catch_warnings():  # restores showwarning and the filters on exit
            warnings.showwarning = _show_warning
            warnings.simplefilter("default", GeometryWarning)  # each distinct warning once per run
            status = command()(args=argv, standalone_mode=False, prog_name="epicycle")
    except SolverError as e:
        err.print(error_line(e))
        return 1
    except EpicycleError as e:
        err.print(error_line(e))
        return 2
    except OSError as e:  # an output the checks before the computation could not foresee
        where = e.filename or "output"
        err.print(f"error: {where}: {e.strerror or e}")
        return 2
    except Exit as e:
        return e.exit_code
    except TyperException as e:
        if type(e).__name__ == "NoArgsIsHelpError":
            e.show()  # prints the help text
            return 0
        err.print(f"error: {e.format_message()}")
        return getattr(e, "exit_code", 2) or 2
    except (Abort, KeyboardInterrupt):
        err.print("error: interrupted")
        return 130
    finally:
        if on_main_thread:
            signal.signal(signal.SIGTERM, sigterm)
        logger.removeHandler(handler)
        logger.setLevel(level)
        logger.propagate = propagate
    # a command's typer.Exit(code) comes back as the return value when not standalone
    return status if type(status) is int else 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
