"""The quartercar command line loads only the verb it runs."""
import subprocess
import sys

import pytest

from quartercar_cli.main import VERBS, build_parser, requested_verb

HEAVY = ("matplotlib", "scipy.signal", "scipy.stats", "scipy.spatial", "quartercar_analysis.recording_metrics")


def modules_loaded_by(code: str) -> set[str]:
    """The HEAVY modules a fresh interpreter has after running code."""
    probe = f"import sys\n{code}\nprint(' '.join(m for m in {HEAVY!r} if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=60, check=True)
    return set(out.stdout.split())


def test_switch_and_help_do_not_import_scipy_signal_or_matplotlib():
    assert modules_loaded_by("from quartercar_cli.main import build_parser; build_parser('switch')") == set()
    assert modules_loaded_by("from quartercar_cli.main import build_parser; build_parser(None)") == set()


@pytest.mark.parametrize("verb", ["simulate", "play", "metrics"])
def test_run_verbs_parse_their_options_without_the_analysis_or_the_bridge_s_rotations(verb):
    # simulate needs scipy.signal only for its metrics at the end, metrics once the file is there; --foxglove
    # is parsed by bridge_core, which must not bring scipy.spatial (urdf_tf's rotations, for the bridge node).
    assert modules_loaded_by(f"from quartercar_cli.main import build_parser; build_parser({verb!r})") == set()


def test_compare_still_gets_its_imports():
    assert "matplotlib" in modules_loaded_by("from quartercar_cli.main import build_parser; build_parser('compare')")


@pytest.mark.parametrize("verb", list(VERBS))
def test_every_verb_builds_its_options_and_lists_the_others(verb, capsys):
    parser = build_parser(verb)
    with pytest.raises(SystemExit) as exit_info:
        parser.parse_args([verb, "--help"])
    assert exit_info.value.code == 0
    assert f"usage: quartercar {verb}" in capsys.readouterr().out
    with pytest.raises(SystemExit):
        parser.parse_args(["--help"])
    listing = capsys.readouterr().out
    assert all(name in listing for name in VERBS)


def test_the_verb_is_the_first_word():
    assert requested_verb(["simulate", "--profile", "sine"]) == "simulate"
    assert requested_verb(["-h"]) is None
    assert requested_verb(["bogus", "simulate"]) is None
    assert requested_verb([]) is None


def test_an_unknown_verb_is_named_with_what_to_use_instead(capsys):
    from quartercar_cli.main import main

    assert main(["launch", "quartercar.launch.py"]) == 2
    error = capsys.readouterr().err.strip()
    assert error.startswith("quartercar: error: 'launch' is not a verb: `quartercar simulate`")
    assert error.endswith("Verbs: " + ", ".join(VERBS)) and "\n" not in error
    assert main(["simulat"]) == 2
    assert "'simulat' is not a verb: `quartercar --help` lists them" in capsys.readouterr().err


def test_version(capsys):
    from quartercar_cli.main import main
    from quartercar_common import __version__

    with pytest.raises(SystemExit) as done:
        main(["--version"])
    assert done.value.code == 0 and capsys.readouterr().out == f"quartercar {__version__}\n"


def completions(line: str) -> list[str]:
    """What the shell would offer for `line` (argcomplete's protocol: the line in COMP_LINE, the answer in a file)."""
    import os
    import tempfile

    with tempfile.NamedTemporaryFile("r") as answer:
        env = {**os.environ, "_ARGCOMPLETE": "1", "_ARGCOMPLETE_IFS": "\n", "COMP_LINE": line,
               "COMP_POINT": str(len(line)), "_ARGCOMPLETE_STDOUT_FILENAME": answer.name}
        subprocess.run(line.split()[:1], env=env, capture_output=True, timeout=60)
        return [word.strip() for word in answer.read().split("\n")]   # a lone match ends with a space


def test_shell_completion_offers_verbs_and_the_verbs_own_options():
    assert completions("quartercar sim") == ["simulate"]
    assert "--profile" in completions("quartercar simulate --pro")     # the verb's options, loaded for it
    assert completions("ros2 topic i") == ["info"]


def test_a_reader_that_stops_early_ends_the_listing_quietly():
    """`quartercar controllers --json | head -1`: the pipe is closed before the verb writes; no error line, 141."""
    process = subprocess.Popen([sys.executable, "-m", "quartercar_cli.main", "controllers", "--json"],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    process.stdout.close()  # long before the verb has its first line ready (imports, entry points)
    err = process.stderr.read()
    assert (process.wait(timeout=60), err) == (141, "")
