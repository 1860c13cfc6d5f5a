"""quartercar: run, record and compare active-suspension scenarios."""
from __future__ import annotations

import argparse
import importlib
import os
import sys

# name: help. Each verb is the module quartercar_cli.verb.<name>, with add_arguments(parser) and run(args).
VERBS = {
    "simulate": "run one scenario as separate ROS 2 node processes",
    "study": "the report's study: every road x controller, with a comparison table",
    "sweep": "a study file's grid of parameters x roads x controllers, in parallel (Dask)",
    "optimize": "a Pareto front of settings against metrics, on the batched engine (NSGA-II)",
    "metrics": "metrics of a recording",
    "play": "replay a recording with its recorded timing (like ros2 bag play)",
    "switch": "make a controller node the active one, live",
    "compare": "metrics side by side and overlaid plots of several recordings",
    "loop": "loop characteristics of a PID on the plant (the report's tables)",
    "frequency": "road transmissibility per controller, measured through the nodes vs the model",
    "tune": "choose PID gains for a crossover and phase margin, or a minimum cost (like pidtune)",
    "controllers": "the registered controllers (entry points quartercar.controllers) and their parameters",
    "roads": "the registered roads (entry points quartercar.roads) and their parameters",
    "urdf": "the plant's URDF (/robot_description), from parameters or the running plant",
}


# Words users type from habit that are not verbs here, and what to use instead.
INSTEAD = {
    "launch": "`quartercar simulate` starts and records every node of a run (or `ros2 run` each node; with a full "
              "ROS install, `ros2 launch quartercar simulate.launch.py`)",
    "run": "`quartercar simulate`, or `ros2 run PACKAGE NODE` for one node",
    "record": "`quartercar simulate` records every run; `ros2 bag record` records any topics",
}


def unknown_verb(argv: list[str]) -> str | None:
    """The one-line error for a first word that is not a verb (None: it is one, or there is none)."""
    first = next((a for a in argv if not a.startswith("-")), None)
    if first is None or first in VERBS:
        return None
    hint = INSTEAD.get(first, "`quartercar --help` lists them")
    return f"quartercar: error: '{first}' is not a verb: {hint}. Verbs: {', '.join(VERBS)}"


def requested_verb(argv: list[str]) -> str | None:
    """The verb on the command line (its first word), if it is one of ours."""
    first = next((a for a in argv if not a.startswith("-")), None)
    return first if first in VERBS else None


def build_parser(verb_to_load: str | None = None) -> argparse.ArgumentParser:
    """Every verb is listed, but only verb_to_load's module is imported for its options.
    Why: all of them together import scipy.signal, scipy.stats and matplotlib, seconds of CPU
    before `quartercar switch` could act or `quartercar simulate` could start a node."""
    from quartercar_common import __version__

    parser = argparse.ArgumentParser(prog="quartercar", description=__doc__)
    parser.add_argument("--version", action="version", version=f"quartercar {__version__}")
    sub = parser.add_subparsers(dest="verb", metavar="VERB")
    for name, help_text in VERBS.items():
        verb = sub.add_parser(name, help=help_text, description=help_text)
        if name == verb_to_load:
            module = importlib.import_module(f"quartercar_cli.verb.{name}")
            module.add_arguments(verb)
            verb.set_defaults(func=module.run)
    return parser


def _complete(parser_for) -> None:
    """Shell completion (argcomplete; `eval "$(register-python-argcomplete quartercar)"`): the line being completed
    is in $COMP_LINE, so the verb whose options to load is read from there. A no-op outside completion."""
    if "_ARGCOMPLETE" not in os.environ:
        return
    try:
        import argcomplete
    except ImportError:
        return
    words = os.environ.get("COMP_LINE", "")[:int(os.environ.get("COMP_POINT", "0") or 0)].split()[1:]
    argcomplete.autocomplete(parser_for(requested_verb(words)))


def main(argv: list[str] | None = None) -> int:
    _complete(build_parser)
    argv = sys.argv[1:] if argv is None else list(argv)
    error = unknown_verb(argv)
    if error:
        print(error, file=sys.stderr)
        return 2
    parser = build_parser(requested_verb(argv))
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return args.func(args)
    except BrokenPipeError:  # `quartercar roads --json | head`: the reader has all it wanted
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # no second error when Python flushes
        return 141  # 128 + SIGPIPE, what a shell pipeline's writer reports
    except KeyboardInterrupt as interrupt:  # a verb's may say what it left behind (simulate: the recording)
        print(f"quartercar: interrupted{f': {interrupt}' if str(interrupt) else ''}", file=sys.stderr)
        return 130
    except (ValueError, RuntimeError, LookupError, OSError) as error:
        print(f"quartercar: error: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
