"""Command-line interface: one click group; each command lives in its own module.

Exit codes, the same for every command:

* 0 — success;
* 2 — bad input: an :class:`~scraperflow.errors.InputError` (scenario field, option value,
  output location, unreadable case folder) or a click usage error. One line on stderr names
  the option or field and its unit; nothing is written;
* 1 — a failed run: the DEM engine failed, outputs could not be written, or an unexpected
  exception, reported as ``internal error: <type>: <message> — this is a bug ...`` (the
  traceback with ``--verbose``, and always in a crash file named in that line);
* 128 + N — interrupted by signal N (130 SIGINT, 143 SIGTERM, 129 SIGHUP): the staged
  outputs are removed and nothing is published.

``--quiet`` prints errors only; ``--verbose`` adds debug lines and tracebacks. Both are
accepted on the group (``scraperflow -q simulate``) and on every command.
"""

from __future__ import annotations

import logging
import os
import shlex
import sys
import tempfile
import traceback

import click

from scraperflow import SCHEMA_VERSION, __version__
from scraperflow.cli import _ui
from scraperflow.cli._types import option_name
from scraperflow.errors import InputError, ScraperflowError

log = logging.getLogger("scraperflow.cli")
#: click >= 8.2 raises this for a bare group (shows the help, exit 2); click 8.1 has no such class.
_NO_ARGS_IS_HELP = getattr(click.exceptions, "NoArgsIsHelpError", ())


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


def _usage_line(err: click.ClickException) -> str:
    """One line for a click error: ``error: --bin [m]: must be ...``."""
    if isinstance(err, click.BadParameter) and not isinstance(err, click.MissingParameter):
        hint = option_name(err.param) if err.param is not None else (
            err.param_hint if isinstance(err.param_hint, str) else "/".join(err.param_hint or ()))
        unit = getattr(err, "unit", "")
        where = f"{hint} [{unit}]" if unit else hint
        return f"error: {where}: {_one_line(err.message)}" if where else f"error: {_one_line(err.message)}"
    if isinstance(err, click.UsageError):
        cmd = err.ctx.command_path if err.ctx is not None else "scraperflow"
        return f"error: {_one_line(err.format_message())} (see '{cmd} --help')"
    return f"error: {_one_line(err.format_message())}"


def _crash_file(exc: BaseException, argv: list[str]) -> str | None:
    """Write the traceback of an internal error to a file in the temporary folder."""
    try:
        fd, path = tempfile.mkstemp(prefix="scraperflow-crash-", suffix=".log")
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(f"# scraperflow {__version__}; schema_version {SCHEMA_VERSION}\n")
            fh.write(f"# command: {shlex.join(argv)}\n# python {sys.version.split()[0]}\n")
            fh.write("".join(traceback.format_exception(type(exc), exc, exc.__traceback__)))
        return path
    except OSError:
        return None


def _interrupted(err: KeyboardInterrupt) -> int:
    from scraperflow import io
    from scraperflow.interrupts import signal_name

    signum = getattr(err, "signum", 2)
    if io.published_targets:
        where = ", ".join(str(p) for p in io.published_targets)
        msg = f"interrupted by {signal_name(signum)} after the outputs were published to {where}"
    else:
        msg = f"interrupted by {signal_name(signum)}: the staged outputs were removed and nothing was published"
    log.warning(msg, extra={"console": False})
    click.echo(f"error: {msg}", err=True)
    return 128 + signum


class _Group(click.Group):
    """The ``scraperflow`` group: one-line errors, the exit codes above, signals, run log."""

    def main(self, args=None, prog_name=None, complete_var=None, standalone_mode=True, **extra):
        self._argv = [str(a) for a in (sys.argv[1:] if args is None else args)]
        if not standalone_mode:
            return super().main(args, prog_name, complete_var, standalone_mode=False, **extra)
        from scraperflow.interrupts import handlers

        with handlers():
            try:
                rv = super().main(args, prog_name, complete_var, standalone_mode=False, **extra)
            except _NO_ARGS_IS_HELP as err:
                err.show()
                sys.exit(err.exit_code)
            except click.ClickException as err:
                click.echo(_usage_line(err), err=True)
                sys.exit(err.exit_code)
            except click.Abort as err:
                if isinstance(err.__cause__, KeyboardInterrupt):
                    sys.exit(_interrupted(err.__cause__))
                click.echo("error: aborted", err=True)
                sys.exit(1)
            except KeyboardInterrupt as err:
                sys.exit(_interrupted(err))
        sys.exit(rv if isinstance(rv, int) else 0)

    def invoke(self, ctx):
        from scraperflow import io

        _ui.reset()
        _ui.configure(quiet=ctx.params.get("quiet"), verbose=ctx.params.get("verbose"))
        io.published_targets.clear()
        argv = ["scraperflow", *getattr(self, "_argv", [])]
        with io.run_log(), _ui.console_logging():
            log.debug(f"command: {shlex.join(argv)}", extra={"console": False})
            log.debug(f"scraperflow {__version__} (schema {SCHEMA_VERSION}), python {sys.version.split()[0]}, "
                      f"cwd {os.getcwd()}", extra={"console": False})
            try:
                return super().invoke(ctx)
            except (click.ClickException, click.exceptions.Exit, click.Abort):
                raise
            except InputError as err:
                click.echo(f"error: {err}", err=True)
                sys.exit(2)
            except ScraperflowError as err:  # DEM engine failures, outputs that could not be written
                click.echo(f"error: {_one_line(err)}", err=True)
                sys.exit(1)
            except KeyboardInterrupt as err:
                sys.exit(_interrupted(err))
            except Exception as err:  # noqa: BLE001 - the last line of defence: no traceback for users
                from scraperflow.interrupts import interruption_in

                wrapped = interruption_in(err)
                if wrapped is not None:  # a signal that a library wrapped in its own error
                    sys.exit(_interrupted(wrapped))
                crash = _crash_file(err, argv)
                where = f"; traceback in {crash}" if crash else ""
                if _ui.settings.verbose:
                    click.echo("".join(traceback.format_exception(type(err), err, err.__traceback__)), err=True,
                               nl=False)
                click.echo(f"internal error: {type(err).__name__}: {_one_line(err)} — this is a bug; please report "
                           f"it with the command line{where}", err=True)
                sys.exit(1)


def _set_quiet(ctx, param, value):
    if value:
        _ui.configure(quiet=True)
    return value


def _set_verbose(ctx, param, value):
    if value:
        _ui.configure(verbose=True)
    return value


def verbosity_options(fn):
    """``--quiet``/``--verbose`` on a command (the same as on the group).

    Every command gets them anyway (:func:`_with_verbosity` at registration); the decorator
    only fixes where they appear in a command's ``--help``.
    """
    fn = click.option("-q", "--quiet", is_flag=True, expose_value=False, callback=_set_quiet,
                      help="Print errors only (no progress, no summary).")(fn)
    fn = click.option("-v", "--verbose", is_flag=True, expose_value=False, callback=_set_verbose,
                      help="Print debug lines and the traceback of an internal error.")(fn)
    return fn


def _with_verbosity(command: click.Command) -> None:
    """Give every command and subgroup below ``command`` the ``-q``/``-v`` options it lacks.

    What the command prints goes through :mod:`scraperflow.cli._ui` (``_ui.echo``,
    ``_ui.console``, ``_ui.info``/``warn``, ``_ui.Progress``), which honours them.
    """
    for sub in getattr(command, "commands", {}).values():
        names = {p.name for p in sub.params}
        if "quiet" not in names and "verbose" not in names:
            verbosity_options(sub)  # appends to sub.params through click's decorator protocol
        _with_verbosity(sub)


@click.group(cls=_Group, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="scraperflow")
@click.option("-q", "--quiet", is_flag=True, help="Print errors only (no progress, no summary).")
@click.option("-v", "--verbose", is_flag=True, help="Print debug lines and the traceback of an internal error.")
def main(quiet: bool, verbose: bool) -> None:
    """scraperflow: coal load, resistance, power and energy of longwall scraper conveyors.

    Exit codes: 0 success, 2 bad input (one line naming the option or field and its unit;
    nothing written), 1 a failed run, 128 + N interrupted by signal N (nothing published).
    """


def _register() -> None:
    # Each module defines its commands and adds them to ``main``; import order = help order.
    from scraperflow.cli import scenario_cmd  # noqa: F401

    for mod in ("simulate", "cycle", "optimize", "rsm", "dem", "report", "calibrate", "sweep", "live"):
        try:
            __import__(f"scraperflow.cli.{mod}")
        except ModuleNotFoundError as err:  # command module not written yet
            if err.name != f"scraperflow.cli.{mod}":
                raise
    _with_verbosity(main)


_register()
