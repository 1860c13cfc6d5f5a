"""`quartercar sweep <TAB>` offers the shipped studies' names and the study files here, through argcomplete's
protocol (COMP_LINE / COMP_POINT) on the verb's parser. The reference: the study files in the source tree."""
from __future__ import annotations

import gc
import io
import os
import pathlib

import argcomplete

from quartercar_cli.main import build_parser

STUDIES = pathlib.Path(__file__).resolve().parents[1] / "src" / "quartercar_scenario" / "studies"


class _Finder(argcomplete.CompletionFinder):
    def _init_debug_stream(self):
        # argcomplete's own wraps fd 9 in a file object, which closes it when collected: in pytest fd 9 is
        # someone else's (a domain lease's lock), and every later test of the worker then fails.
        argcomplete.io.debug_stream = io.StringIO()


def _offered(line: str, monkeypatch) -> list[str]:
    for name, value in {"_ARGCOMPLETE": "1", "_ARGCOMPLETE_IFS": "\n", "COMP_LINE": line,
                        "COMP_POINT": str(len(line))}.items():
        monkeypatch.setenv(name, value)
    output, exits = io.StringIO(), []
    _Finder()(build_parser("sweep"), output_stream=output, exit_method=exits.append)
    assert exits == [0]
    return output.getvalue().split("\n")


def test_sweep_tab_offers_the_shipped_studies_and_the_study_files_here(monkeypatch, tmp_path):
    shipped = sorted(path.stem for path in STUDIES.glob("*.yaml"))
    assert {"section_4_5", "stiffness"} <= set(shipped)
    monkeypatch.chdir(tmp_path)
    (tmp_path / "my_study.yaml").write_text("name: mine\n")
    (tmp_path / "notes.txt").write_text("")
    (tmp_path / "studies").mkdir()
    assert _offered("quartercar sweep s", monkeypatch) == [*(n for n in shipped if n.startswith("s")), "studies/"]
    offered = _offered("quartercar sweep ", monkeypatch)
    assert [word for word in offered if not word.startswith("-")] == [*shipped, "studies/", "my_study.yaml"]


def test_completing_in_process_leaves_the_processs_file_descriptors_open(monkeypatch, tmp_path):
    with open(tmp_path / "held", "w") as held:
        saved = os.dup(9) if _is_open(9) else None
        os.dup2(held.fileno(), 9)
        try:
            for _ in range(2):  # the second replaces the first's debug stream, which is then collected
                _offered("quartercar sweep s", monkeypatch)
            gc.collect()
            assert _is_open(9)
        finally:
            if saved is not None:
                os.dup2(saved, 9)
                os.close(saved)
            else:
                os.close(9)


def _is_open(fd: int) -> bool:
    try:
        os.fstat(fd)
    except OSError:
        return False
    return True
