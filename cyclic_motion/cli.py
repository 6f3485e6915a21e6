"""The one command line: ``python -m cyclic_motion`` and ``blender -b -c cyclic_motion``.

Each command lives in a module of :mod:`cyclic_motion.commands` exposing
``add_parser(subparsers)``; the parser it adds sets ``func(args) -> int``.
Commands that need Blender import ``bpy`` inside their function, so the others
run in a Python without it.

Every command exits non-zero with one line on stderr for bad input (the
traceback only with ``--debug``) and writes no partial output.
"""

import argparse
import importlib
import sys

from .core.errors import CyclicMotionError

#: Modules of cyclic_motion.commands, in help order.
COMMAND_MODULES = ("mocap", "learning", "walks", "footage", "camera", "tracking", "demo")


def build_parser():
    """Return the top-level :class:`argparse.ArgumentParser` with every command."""
    parser = argparse.ArgumentParser(
        prog="cyclic_motion",
        description="Learn and track cyclic human motion (Ormoneit et al., NIPS 2000).",
    )
    parser.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for name in COMMAND_MODULES:
        try:
            module = importlib.import_module(f".commands.{name}", __package__)
        except ModuleNotFoundError as exc:
            if exc.name and exc.name.endswith(f"commands.{name}"):
                continue  # a command module not written yet
            raise
        module.add_parser(sub)
    return parser


def main(argv=None):
    """Run the command line.

    Parameters
    ----------
    argv : list of str, optional
        Arguments without the program name; ``sys.argv[1:]`` by default.

    Returns
    -------
    int
        Exit status: 0 on success, 2 for a usage or input error.
    """
    parser = build_parser()
    argv = sys.argv[1:] if argv is None else list(argv)
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except CyclicMotionError as exc:
        if args.debug:
            raise
        print(f"cyclic_motion {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"cyclic_motion {args.command}: interrupted", file=sys.stderr)
        return 130
