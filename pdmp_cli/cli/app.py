"""The ``pdmp`` command: the root typer app and its one error boundary.

Exit codes: 0 success; 1 ``pdmp check`` found a problem; 2 usage error (bad option or value);
3 bad input data or model file; 70 internal error (a bug); 74 an output could not be written (an
operating-system error: disk full, read-only, file too large); 129 / 130 / 143 hung up /
interrupted / terminated (SIGHUP, SIGINT, SIGTERM; temporary files removed); 141 output pipe
closed.
"""

from __future__ import annotations

import functools
import importlib
import os
import signal
import sys
import warnings
from collections.abc import Callable
from typing import Annotated, Any

import typer

from pdmp_cli import __version__
from pdmp_cli.cli import output

EXIT_INTERNAL = 70
EXIT_IO = 74
# typer's own control flow and usage errors (it vendors click; these are its public names).
_TYPER_EXCEPTIONS = (
    typer.Exit,
    typer.Abort,
    typer.BadParameter,
    typer.BadParameter.__mro__[1],
)  # UsageError
EXIT_INTERRUPTED = 130
EXIT_CLOSED_PIPE = 141


def boundary(command: Callable[..., Any]) -> Callable[..., Any]:
    """Turn pdmp's own errors into one line on stderr and a documented exit code."""

    @functools.wraps(command)
    def run(*args: Any, **kwargs: Any) -> Any:
        from pdmp_cli.core.errors import PdmpError

        try:
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                try:
                    return command(*args, **kwargs)
                finally:
                    # Library warnings (a Karcher mean that did not converge, ...) as one line.
                    for message in dict.fromkeys(str(w.message) for w in caught):
                        output.info(f"warning: {message}")
        except PdmpError as exc:
            if os.environ.get("PDMP_DEBUG"):
                raise
            output.error(exc)
            raise typer.Exit(exc.exit_code) from None
        except output.ClosedPipe:
            raise typer.Exit(EXIT_CLOSED_PIPE) from None
        except KeyboardInterrupt as exc:
            signum = getattr(exc, "signum", signal.SIGINT)
            what = {signal.SIGINT: "interrupted"}.get(
                signum, f"stopped by {signal.Signals(signum).name}"
            )
            rows = output.STDOUT_ROWS[0]
            files = output.FILES_WRITTEN
            done = (
                f"{rows} line(s) had gone to stdout, the output is incomplete"
                if rows
                else ("" if files else "no output written")
            )
            if files:
                kept = f"{', '.join(files)} written whole before (the last checkpoint)"
                done = f"{done}; {kept}" if done else kept
            if output.PUBLISHED[0]:
                sent = f"{output.PUBLISHED[0]} message(s) had been published"
                done = sent if done == "no output written" else f"{done}; {sent}"
            output.error(f"{what}; {done}")
            raise typer.Exit(128 + int(signum)) from None
        except OSError as exc:
            if os.environ.get("PDMP_DEBUG"):
                raise
            # The operating system refused (disk full, read-only, name too long, ...): the
            # user's environment, not a bug.
            where = f"{exc.filename}: " if exc.filename else ""
            output.error(f"{where}{exc.strerror or exc}")
            raise typer.Exit(EXIT_IO) from None
        except Exception as exc:
            if os.environ.get("PDMP_DEBUG") or isinstance(exc, _TYPER_EXCEPTIONS):
                raise
            # A bug, not bad input: still one line, but say how to get the details.
            output.error(
                f"internal error: {type(exc).__name__}: {exc} (run with PDMP_DEBUG=1 for the "
                "traceback, and please report it)"
            )
            raise typer.Exit(EXIT_INTERNAL) from None

    return run


def _version(value: bool) -> None:
    if value:
        typer.echo(f"pdmp {__version__}")
        raise typer.Exit()


def root(
    version: Annotated[
        bool,
        typer.Option("--version", callback=_version, is_eager=True, help="Show the version."),
    ] = False,
) -> None:
    """pdmp: periodic DMPs for orientation trajectories."""


COMMANDS: dict[str, tuple[str, str, str]] = {
    "inspect": ("ingest", "INSPECT_HELP", "inspect_command"),
    "ingest": ("ingest", "INGEST_HELP", "ingest_command"),
    "phase": ("phase", "HELP", "phase_command"),
    "fit": ("fit", "HELP", "fit_command"),
    "generate": ("generate", "HELP", "generate_command"),
    "follow": ("follow", "HELP", "follow_command"),
    "check": ("check", "HELP", "check_command"),
    "plot": ("plot", "HELP", "plot_command"),
}
"""Each command: its module in ``pdmp_cli.cli``, the names of its help text and function."""


def build_app(only: str | None = None) -> typer.Typer:
    """The ``pdmp`` app with every command, or with the command ``only`` alone: a run of one
    command then imports one command module and has typer read one signature (~10 ms less
    start-up than all eight); ``--help``, completion and mistyped names get the full app."""
    root_app = typer.Typer(
        name="pdmp",
        help="Learn periodic orientation movements (unit quaternions) with periodic DMPs and "
        "reproduce them.\n\nPipeline: pdmp fit demo.csv -o model.json; "
        "pdmp generate model.json --cycles 10 | pdmp check -; "
        "pdmp plot model.json --demo demo.csv -o fig.png",
        no_args_is_help=True,
        add_completion=True,
        # Plain click help: rich's renderer costs ~110 ms of imports on every --help.
        rich_markup_mode=None,
        pretty_exceptions_show_locals=False,
        context_settings={"help_option_names": ["-h", "--help"]},
    )
    root_app.callback()(root)
    for name, (module, help_name, function) in COMMANDS.items():
        if only is None or name == only:
            command = importlib.import_module(f"pdmp_cli.cli.{module}")
            help_text = getattr(command, help_name)
            root_app.command(name, help=help_text)(boundary(getattr(command, function)))
    return root_app


def __getattr__(name: str) -> Any:
    """``app``, the full ``pdmp`` app (:func:`build_app`), built on first use."""
    if name == "app":
        globals()["app"] = built = build_app()
        return built
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


_USAGE_ERROR = typer.BadParameter.__mro__[1]  # click's UsageError
_CLICK_EXCEPTION = _USAGE_ERROR.__mro__[1]  # click's ClickException


class Stopped(KeyboardInterrupt):
    """SIGTERM or SIGHUP, raised like Ctrl-C so that every ``finally`` removes its temporary
    files; ``signum`` sets the exit code (128 + signal)."""

    def __init__(self, signum: int) -> None:
        super().__init__(signum)
        self.signum = signum


def _stop(signum: int, _frame: Any) -> None:
    raise Stopped(signum)


def main() -> None:
    """Console entry point (also ``python -m pdmp_cli``).

    typer runs in non-standalone mode so that usage errors, like data errors, are one line
    (``pdmp: error: ...``, exit 2) instead of click's usage block.
    """
    # pdmp's matrices are small (50 x 50 normal equations, 65536-row chunks): a multi-threaded
    # BLAS only adds thread start-up and, on a busy robot PC, contention. Set before numpy loads.
    for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, "1")
    for name in ("SIGTERM", "SIGHUP"):  # (Windows has no SIGHUP)
        sig = getattr(signal, name, None)
        if sig is not None:
            signal.signal(sig, _stop)
    try:
        args = sys.argv[1:]
        only = args[0] if args and args[0] in COMMANDS else None
        code = build_app(only)(prog_name="pdmp", standalone_mode=False)
    except KeyboardInterrupt as exc:
        sys.exit(128 + int(getattr(exc, "signum", signal.SIGINT)))
    except typer.Abort:
        sys.exit(EXIT_INTERRUPTED)
    except _USAGE_ERROR as exc:
        if type(exc).__name__ == "NoArgsIsHelpError":  # bare `pdmp`: the help, as a usage error
            typer.echo(exc.format_message(), err=True)
            sys.exit(exc.exit_code)
        ctx = getattr(exc, "ctx", None)
        hint = f" (see '{ctx.command_path} --help')" if ctx is not None else ""
        output.error(" ".join(exc.format_message().split()) + hint)
        sys.exit(exc.exit_code)
    except _CLICK_EXCEPTION as exc:
        output.error(" ".join(exc.format_message().split()))
        sys.exit(exc.exit_code)
    sys.exit(code if isinstance(code, int) else 0)
