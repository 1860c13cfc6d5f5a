"""`quartercar sweep <TAB>` offers the shipped studies' names and the study files here, through argcomplete's
protocol (COMP_LINE / COMP_POINT) on the verb's parser. The reference: the study files in the source tree."""
from __future__ import annotations

import io
import pathlib

import argcomplete

from quartercar_cli.main import build_parser

STUDIES = pathlib.Path(__file__).resolve().parents[1] / "src" / "quartercar_scenario" / "studies"


def _offered(line: str, monkeypatch) -> list[str]:
    for name, value in {"_ARGCOMPLETE": "1", "_ARGCOMPLETE_IFS": "\n", "COMP_LINE": line,
                        "COMP_POINT": str(len(line))}.items():
        monkeypatch.setenv(name, value)
    output, exits = io.StringIO(), []
    argcomplete.autocomplete(build_parser("sweep"), output_stream=output, exit_method=exits.append)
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
