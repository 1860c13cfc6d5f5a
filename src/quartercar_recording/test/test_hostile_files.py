"""Hostile MCAP files through the real command lines: a line or a warning, never a traceback, in bounded memory
and time. Each file is a small valid recording with a few bytes patched (hostile_files)."""
import os
import resource
import subprocess
import sys

import hostile_files as hostile
import pytest

MEMORY_CAP_BYTES = 1 << 30   # address space of each command: the valid file plays under it
TIMEOUT_S = 20


def _cap_memory() -> None:
    resource.setrlimit(resource.RLIMIT_AS, (MEMORY_CAP_BYTES, MEMORY_CAP_BYTES))


def run_all(*commands: list[str]) -> list[subprocess.CompletedProcess]:
    """Run the commands side by side, each under the memory cap; every one must end within TIMEOUT_S."""
    procs = [subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                              stdin=subprocess.DEVNULL, preexec_fn=_cap_memory) for command in commands]
    results = []
    try:
        for command, proc in zip(commands, procs):
            out, err = proc.communicate(timeout=TIMEOUT_S)
            results.append(subprocess.CompletedProcess(command, proc.returncode, out, err))
    finally:
        for proc in procs:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
    for result in results:
        text = result.stdout + result.stderr
        assert "Traceback" not in text and "MemoryError" not in text, (result.args, text[-3000:])
    return results


def play(path):
    return ["quartercar", "play", path]


def metrics(path):
    return ["quartercar", "metrics", path]


def bag_info(path):
    return ["ros2", "bag", "info", path]


def road_from(path):
    """What `quartercar simulate --road-from PATH` reads of the file before the run: its provenance record."""
    code = ("import sys; from quartercar_scenario.provenance import provenance; "
            "from quartercar_scenario.scenario import Scenario; "
            "provenance(Scenario(road_from=sys.argv[1]), {}, 0)")
    return [sys.executable, "-c", code, path]


def load(path):
    """quartercar.load in Python, its warnings on stderr."""
    return [sys.executable, "-c", "import sys, quartercar; quartercar.load(sys.argv[1])", path]


def warnings(result) -> str:
    return "\n".join(line for line in result.stderr.splitlines() if "warning" in line.lower())


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    folder = tmp_path_factory.mktemp("hostile")
    good = str(folder / "good.mcap")
    data = hostile.write_valid(good)
    plain = hostile.write_valid(str(folder / "plain.mcap"), compression="")
    streamed = hostile.write_valid(str(folder / "streamed.mcap"), content_size=False)
    killed = hostile.write_valid(str(folder / "killed.mcap"), close=False, content_size=False)
    made = {"good": good, "plot": str(folder / "compare.png")}
    for name, content in [("corrupt_zstd", hostile.corrupt_zstd_chunk(data)),
                          ("records_2_40", hostile.huge_records_length(data)),
                          ("message_2_40", hostile.huge_message_length(plain)),
                          ("declares_2_gib", hostile.huge_uncompressed_size(streamed)),
                          ("killed_declares_2_gib", hostile.huge_uncompressed_size(killed)),
                          ("garbage_schemas", hostile.garbage_schemas(data))]:
        made[name] = str(folder / f"{name}.mcap")
        with open(made[name], "wb") as f:
            f.write(content)
    return made


def test_the_valid_file_passes_under_the_memory_cap(files):
    played, measured, info = run_all(play(files["good"]), metrics(files["good"]), bag_info(files["good"]))
    assert played.returncode == 0 and "published 2000 messages" in played.stdout, played.stderr
    assert measured.returncode == 0 and "rms_body_accel_mps2" in measured.stdout, measured.stderr
    assert info.returncode == 0 and "Messages:          2400" in info.stdout, info.stderr
    assert not warnings(played) + warnings(measured) + info.stderr


def test_a_corrupt_zstd_chunk_is_skipped_with_a_warning(files):
    played, measured, loaded = run_all(play(files["corrupt_zstd"]), metrics(files["corrupt_zstd"]),
                                       load(files["corrupt_zstd"]))
    # The first of 19 chunks is lost: 20 steps of 400 fewer for the player (5 topics, /clock is not replayed).
    assert played.returncode == 0 and "published 1948 messages" in played.stdout, played.stderr
    assert "skipped an unreadable chunk (chunk does not decompress" in warnings(played)
    assert measured.returncode == 0 and "skipped an unreadable chunk" in warnings(measured)
    assert loaded.returncode == 0 and "skipped an unreadable chunk" in warnings(loaded)


def test_a_records_length_of_2_40_is_refused_with_a_warning(files):
    played, measured, info = run_all(play(files["records_2_40"]), metrics(files["records_2_40"]),
                                     bag_info(files["records_2_40"]))
    said = f"a chunk declares {1 << 40} bytes of records, more than its record holds"
    assert played.returncode == 0 and "published 1948 messages" in played.stdout, played.stderr
    assert said in warnings(played)
    assert measured.returncode == 0 and said in warnings(measured)
    assert info.returncode == 0 and said in info.stderr


def test_a_message_length_of_2_40_ends_its_chunk_with_a_warning(files):
    played, measured = run_all(play(files["message_2_40"]), metrics(files["message_2_40"]))
    # The records before it (the chunk's first /clock message) are whole; the chunk's others are lost.
    assert played.returncode == 0, played.stderr
    assert "a chunk ends in the middle of a record" in warnings(played)
    assert "Failed to publish" not in played.stderr
    assert measured.returncode == 0 and "/plant/joint_states: skipped 1 malformed messages" in warnings(measured)


def test_a_chunk_declaring_2_gib_is_refused_in_bounded_memory(files):
    said = f"a chunk declares {2 << 30} bytes uncompressed, more than the reader's cap"
    complete, killed = files["declares_2_gib"], files["killed_declares_2_gib"]
    assert os.path.getsize(killed) < 100_000
    results = run_all(play(complete), bag_info(complete), metrics(complete), play(killed), bag_info(killed))
    played, info, measured, played_killed, info_killed = results
    assert played.returncode == 0 and "published 0 messages" in played.stdout and said in warnings(played)
    assert info.returncode == 0 and said in info.stderr
    assert measured.returncode == 2 and said in measured.stderr and len(measured.stderr.splitlines()) == 1
    for result in (played_killed, info_killed):   # nothing readable: one line
        assert result.returncode in (1, 2) and said in result.stderr, result.stderr
        assert len(result.stderr.strip().splitlines()) == 1, result.stderr


def test_compare_and_road_from_warn_about_a_damaged_file(files):
    compared, replayed = run_all(["quartercar", "compare", "--plot", files["plot"], files["good"],
                                  files["corrupt_zstd"]], road_from(files["corrupt_zstd"]))
    assert compared.returncode == 0, compared.stderr
    assert f"warning: {files['corrupt_zstd']}: skipped an unreadable chunk" in compared.stderr
    assert files["good"] + ":" not in warnings(compared)
    assert replayed.returncode == 0, replayed.stderr
    assert f"warning: --road-from {files['corrupt_zstd']}: skipped an unreadable chunk" in replayed.stderr


def test_garbage_schemas_give_one_line_naming_the_schema(files):
    (measured,) = run_all(metrics(files["garbage_schemas"]))
    assert measured.returncode == 2
    line = measured.stderr.strip()
    assert len(line.splitlines()) == 1 and "/plant/joint_states: schema not understood" in line, line
