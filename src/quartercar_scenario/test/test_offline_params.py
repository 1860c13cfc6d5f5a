"""The offline engine applies a --params file as the nodes would: the sections for /** or a node of the run."""
import json


def offline_metrics(capsys, tmp_path, *args):
    """`quartercar simulate --engine offline ... --json` through the command's main() in this process (the offline
    engine starts no process): its metrics but the timings."""
    from quartercar_cli.main import main

    output = tmp_path / f"run{len(list(tmp_path.glob('*.mcap')))}.mcap"
    capsys.readouterr()
    code = main(["simulate", "--engine", "offline", "--profile", "step", "--duration", "4", "--json", "--output",
                 str(output), *args])
    out, err = capsys.readouterr()
    assert code == 0, err
    values = json.loads(out)
    return {k: v for k, v in values.items() if k not in {"wall_time_s", "steps_per_s", "recording",
                                                        "controller_compute_p50_us", "controller_compute_p99_us"}}


def test_a_params_file_reaches_the_offline_run_as_set_does(tmp_path, capsys):
    params = tmp_path / "gains.yaml"
    params.write_text("pid_controller:\n  ros__parameters:\n    kp: 1.0e4\n"
                      "skyhook_controller:\n  ros__parameters:\n    output_limit: 1.0\n"  # not a node of this run
                      "/**:\n  ros__parameters:\n    sprung_mass: 320.0\n")
    from_file = offline_metrics(capsys, tmp_path, "--params", str(params))
    from_sets = offline_metrics(capsys, tmp_path, "--set", "kp=1e4", "--set", "sprung_mass=320")
    default = offline_metrics(capsys, tmp_path)
    assert from_file == from_sets
    assert from_file["overshoot_pct"] != default["overshoot_pct"]
    assert from_file["peak_force_n"] > 1.0  # the skyhook section's limit did not reach the PID
