"""The `programs` and `simulate` subcommands (registered on a bare parser here; the integrator adds
robocell.export.cli to robocell.cli.COMMAND_MODULES)."""
import argparse
import json

from robocell.export import cli, write_plan
from robocell.export.fixtures import make_plan


def _run(argv):
    parser = argparse.ArgumentParser()
    cli.register(parser.add_subparsers())
    args = parser.parse_args(argv)
    return args.func(args)


def test_programs_and_simulate(tmp_path, capsys):
    plan = make_plan(seed=5, num_robots=3, num_tasks=3, num_zones=5, runs=10)
    path = write_plan(plan, tmp_path / "plan.json")
    assert _run(["programs", str(path), "--out", str(tmp_path)]) == 0
    assert (tmp_path / "programs" / "interlocks.csv").exists()
    assert (tmp_path / "programs" / "R1.mod").exists() and (tmp_path / "programs" / "R3.src").exists()
    capsys.readouterr()
    assert _run(["simulate", str(path), "--runs", "200", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["fixed_order"]["collisions"] == 0 and out["fixed_order"]["deadlocks"] == 0
    assert out["fixed_order"]["stats"]["finished"] == 200
    # fixed order reproduces the plan's cycle time without perturbation
    assert _run(["simulate", str(path), "--runs", "1", "--perturbation", "0", "--json",
                 "--policy", "fixed_order"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert abs(out["fixed_order"]["stats"]["mean"] - plan["cycle_time"]) < 1e-6
