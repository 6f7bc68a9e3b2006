"""The `hlp` command, built from the declarations of `pipeline/stages.py`: parse, check the
inputs and outputs, call the command's `main(args)`.

A user's mistake (a bad argument, params key, input file or output folder) ends with one
line naming what is wrong and exit status 2; Ctrl-C with 130, SIGTERM with 143, the stage's
worker processes stopped first; a full disk or a file-size limit with one line and 1 (the
previous output intact); a closed stdout quietly with 141.
"""

from __future__ import annotations

import argparse
import atexit
import contextlib
import errno
import os
import signal
import sys

from pipeline.errors import HlpError
from pipeline.stages import BY_NAME, COMMANDS


def build_parser() -> argparse.ArgumentParser:
    """Every command of `stages.COMMANDS` as a subcommand; its --help shows the defaults."""
    parser = argparse.ArgumentParser(
        prog="hlp", description="Human-like planning pipeline (Hasan et al., ICRA 2020)."
    )
    sub = parser.add_subparsers(dest="command", required=True)
    for command in COMMANDS:
        p = sub.add_parser(
            command.name, help=command.help, formatter_class=argparse.ArgumentDefaultsHelpFormatter
        )
        for arg in command.args:
            p.add_argument(*arg.flags, help=arg.help, **arg.options)
    return parser


def _check_inputs(args: argparse.Namespace) -> None:
    """Every input folder named (or defaulted) exists, is not empty, and is the output of
    the stage that makes it (`stages.Arg.input`)."""
    from pipeline.inputs import input_folder

    for arg in BY_NAME[args.command].inputs():
        value = getattr(args, arg.dest, None)
        if value is not None:
            input_folder(value, arg.flags[0], arg.input or None)


def _check_outputs(args: argparse.Namespace) -> None:
    """Files and folders a command writes besides --out, checked before any work."""
    from pipeline.atomic import check_file, check_folder

    if getattr(args, "rrd", None):
        check_file(args.rrd, "--rrd")
    if getattr(args, "save", None):
        check_file(args.save, "--save")
    if getattr(args, "reports", None):
        check_folder(args.reports, "--reports")


_FULL = (errno.ENOSPC, errno.EFBIG, errno.EDQUOT)  # a full disk, a file-size or quota limit


def _limit(exc: OSError) -> int | None:
    """The errno of a full disk or a size limit (Python's, or in pyarrow's message)."""
    if exc.errno in _FULL:
        return exc.errno
    text = str(exc)
    return next((e for e in _FULL if f"errno {e}]" in text or os.strerror(e) in text), None)


def _terminate(signum, frame):
    raise SystemExit(128 + signum)


@contextlib.contextmanager
def _ctrl_c_after():
    """Ctrl-C held back until the block ends, then raised: an import it interrupted would
    leave half-initialised modules (a C extension's ImportError, not an interrupt)."""
    caught = []
    previous = signal.getsignal(signal.SIGINT)
    if previous is signal.SIG_IGN:  # a background job: Ctrl-C does not reach it anyway
        yield
        return
    signal.signal(signal.SIGINT, lambda signum, frame: caught.append(signum))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
    if caught:
        raise KeyboardInterrupt


def _interrupted(exc: BaseException) -> bool:
    """A KeyboardInterrupt, or an error it caused (an import it broke)."""
    while exc is not None:
        if isinstance(exc, KeyboardInterrupt):
            return True
        exc = exc.__cause__ or exc.__context__
    return False


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    previous = signal.signal(signal.SIGTERM, _terminate)  # SystemExit unwinds the pools
    try:
        _check_inputs(args)
        _check_outputs(args)
        with _ctrl_c_after():
            function = BY_NAME[args.command].function()  # imports the stage's libraries
        return function(args)
    except HlpError as exc:
        print(f"hlp {args.command}: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"hlp {args.command}: interrupted", file=sys.stderr)
        return 130
    except ImportError as exc:
        if not _interrupted(exc):
            raise
        print(f"hlp {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # `hlp plan ... | head`: the reader has gone; end quietly
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 128 + signal.SIGPIPE
    except OSError as exc:
        code = _limit(exc)
        if code is None:
            raise
        where = f" writing {exc.filename}" if exc.filename else ""
        print(
            f"hlp {args.command}: {os.strerror(code).lower()}{where}; "
            "the previous output is intact",
            file=sys.stderr,
        )
        return 1
    except SystemExit as exc:
        if exc.code == 128 + signal.SIGTERM:
            print(f"hlp {args.command}: terminated", file=sys.stderr)
        raise
    finally:
        signal.signal(signal.SIGTERM, previous)


def entry() -> None:
    """The `hlp` executable: main's status is the process's. After Ctrl-C the process runs
    its exit handlers (multiprocessing's clean-up among them) and ends with os._exit:
    CPython marks a KeyboardInterrupt that passed through an `exec()` inside an import it
    interrupted (scipy has one) as unhandled, and would end the process by SIGINT at exit
    instead of with 130."""
    code = main()
    if code == 130:
        atexit._run_exitfuncs()
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(130)
    sys.exit(code)


if __name__ == "__main__":
    entry()
