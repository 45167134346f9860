import json

import pytest

from pile_drake.cli import main


def test_run_writes_json_and_figures(tmp_path, capsys):
    out = tmp_path / "out.json"
    code = main(
        [
            "run",
            "--model",
            "oracle",
            "--target",
            "square",
            "--carrots",
            "20",
            "--pushes",
            "2",
            "--seed",
            "0",
            "--oracle-subset",
            "6",
            "--json",
            str(out),
            "--images",
            str(tmp_path / "seq.png"),
            "--plot",
            str(tmp_path / "descent.png"),
            "--no-progress",
        ]
    )
    assert code == 0
    r = json.loads(out.read_text())
    assert r["carrots"] == 20 and len(r["steps"]) == 2
    assert (tmp_path / "seq.png").stat().st_size > 1000 and (tmp_path / "descent.png").stat().st_size > 1000
    assert "oracle seed 0" in capsys.readouterr().out


def test_bad_input_is_a_clear_error(tmp_path, capsys):
    assert main(["run", "--target", "hexagon", "--pushes", "1", "--no-progress"]) == 2
    assert "unknown target 'hexagon'" in capsys.readouterr().err
    assert main(["run", "--carrots", "0", "--pushes", "1", "--no-progress"]) == 2
    assert "--carrots must be in [1, 2000], got 0" in capsys.readouterr().err  # the flag, not PileParams.count
    assert main(["run", "--norm", "3", "--pushes", "1", "--no-progress"]) == 2
    assert "norm" in capsys.readouterr().err
    assert not list(tmp_path.iterdir())


def test_collect_fit_evaluate_inspect_and_run_linear(tmp_path, capsys):
    push, test = tmp_path / "push.zarr", tmp_path / "test.zarr"
    assert (
        main(
            [
                "collect",
                "--kind",
                "push-frame",
                "--samples",
                "20",
                "--seed",
                "0",
                "--out",
                str(push),
                "--resolution",
                "8",
                "--chunk",
                "10",
                "--carrots",
                "30-60",
                "--no-progress",
            ]
        )
        == 0
    )
    assert (
        main(
            [
                "collect",
                "--kind",
                "random",
                "--samples",
                "10",
                "--seed",
                "1",
                "--out",
                str(test),
                "--resolution",
                "8",
                "--chunk",
                "10",
                "--no-progress",
            ]
        )
        == 0
    )
    model = tmp_path / "m"
    assert (
        main(
            ["fit", "--data", str(push), "--method", "nnls", "--out", str(model), "--test", str(test), "--no-progress"]
        )
        == 0
    )
    meta = json.loads((tmp_path / "m.json").read_text())
    assert meta["test"]["n"] == 10 and meta["method"] == "nnls"
    out = tmp_path / "pred.json"
    # the registry finds a model of the test set's resolution in $PILE_DRAKE_MODELS
    import os

    os.environ["PILE_DRAKE_MODELS"] = str(tmp_path)
    try:
        (tmp_path / "m.npz").rename(tmp_path / "linear_nnls_8.npz")
        (tmp_path / "m.json").rename(tmp_path / "linear_nnls_8.json")
        assert (
            main(["evaluate", "prediction", "--models", "identity,linear", "--test", str(test), "--json", str(out)])
            == 0
        )
        r = json.loads(out.read_text())
        assert r["n"] == 10 and set(r["models"]) == {"identity", "linear"}
        assert set(r["models"]["linear"]) == {"mean_frobenius", "std_frobenius"}
        model8 = str(tmp_path / "linear_nnls_8.npz")
        assert main(["inspect", "kernels", "--model-path", model8, "--out", str(tmp_path / "k"), "--bin", "2"]) == 0
        assert (tmp_path / "k" / "kernels_l0.12.png").stat().st_size > 1000
        # an 8x8 model cannot drive the 32x32 default loop
        assert main(["run", "--model", "linear", "--model-path", model8, "--pushes", "1", "--no-progress"]) == 2
        assert "8x8 images, but the loop uses 32x32" in capsys.readouterr().err
        # and without a 32x32 file in $PILE_DRAKE_MODELS the error says what is missing
        assert main(["run", "--model", "linear", "--pushes", "1", "--no-progress"]) == 2
        err = capsys.readouterr().err
        assert f"no linear model for 32x32 images in {str(tmp_path)!r} (there: 8x8; expected linear_nnls_32.npz)" in err
    finally:
        del os.environ["PILE_DRAKE_MODELS"]
    assert main(["evaluate", "prediction", "--models", "oracle", "--test", str(test)]) == 2


def test_run_with_the_shipped_linear_model(tmp_path):
    out = tmp_path / "lin.json"
    assert (
        main(["run", "--model", "linear", "--carrots", "50", "--pushes", "3", "--json", str(out), "--no-progress"]) == 0
    )
    r = json.loads(out.read_text())
    assert r["model"] == "linear" and len(r["steps"]) == 3
    assert r["final"]["V_true"] < r["initial"]["V_true"]
    assert all(s["control_seconds"] >= 0 for s in r["steps"])


def test_run_with_the_arm_and_the_rendered_camera(tmp_path, capsys):
    out = tmp_path / "arm.json"
    assert (
        main(
            [
                "run",
                "--arm",
                "--camera",
                "rendered",
                "--model",
                "linear",
                "--pushes",
                "1",
                "--seed",
                "3",
                "--json",
                str(out),
                "--no-progress",
            ]
        )
        == 0
    )
    r = json.loads(out.read_text())
    assert r["arm"] is True and r["camera"] == "rendered" and r["push_period_s"] == 6.0
    assert r["arm_tracking"]["pushes"] == 1 and r["arm_tracking"]["max_contact_tracking_error_m"] < 0.005
    assert 0 <= r["camera_vs_raster_mean_abs"] < 0.05
    assert "arm: tracking" in capsys.readouterr().out


def test_run_on_the_multibody_pile(tmp_path, capsys):
    out = tmp_path / "mb.json"
    assert (
        main(
            [
                "run",
                "--plant",
                "multibody",
                "--model",
                "linear",
                "--carrots",
                "30",
                "--pushes",
                "2",
                "--json",
                str(out),
                "--no-progress",
            ]
        )
        == 0
    )
    r = json.loads(out.read_text())
    assert r["plant"] == "multibody" and len(r["steps"]) == 2
    assert all(s["max_piece_speed"] < 1e-3 for s in r["steps"])


def test_a_pile_fault_exits_4_naming_the_push_and_keeps_what_finished(tmp_path, capsys, monkeypatch):
    from pile_drake.multibody.physics import MultibodyPilePhysics
    from pile_drake.util.faults import PileFault

    calls = {"n": 0}
    real = MultibodyPilePhysics.check

    def failing(self, state):
        calls["n"] += 1
        if calls["n"] == 30:
            raise PileFault("carrot 2 has a non-finite pose or velocity")
        return real(self, state)

    monkeypatch.setattr(MultibodyPilePhysics, "check", failing)
    out = tmp_path / "fault.json"
    assert (
        main(
            [
                "run",
                "--plant",
                "multibody",
                "--model",
                "identity",
                "--carrots",
                "20",
                "--pushes",
                "3",
                "--json",
                str(out),
                "--no-progress",
            ]
        )
        == 4
    )
    err = capsys.readouterr().err.strip().splitlines()
    r = json.loads(out.read_text())
    k = r["fault"]["push"]
    assert r["partial"] and len(r["steps"]) == k >= 1
    assert len(err) == 1 and f"failed during push {k + 1} of 3" in err[0] and "carrot 2 has a non-finite" in err[0]


def absent_cluster_addresses():
    """Addresses where no Ray cluster runs: a closed port, a name that does not resolve,
    and 'auto' when Ray's lookup finds no cluster on this machine."""
    addresses = ["127.0.0.1:1", "no-such-host.invalid:6379"]
    try:
        from ray._private.services import find_bootstrap_address, find_gcs_addresses

        if not find_gcs_addresses() and not find_bootstrap_address(None):
            addresses.append("auto")
    except ImportError:
        pass
    return addresses


@pytest.mark.parametrize("address", absent_cluster_addresses())
def test_an_absent_ray_cluster_is_refused_in_seconds(tmp_path, capsys, monkeypatch, address):
    import time

    pytest.importorskip("ray")
    monkeypatch.delenv("RAY_ADDRESS", raising=False)
    out = tmp_path / "s.json"
    started = time.monotonic()
    code = main(
        ["sweep", "--ray-address", address, "--seeds", "0", "--pushes", "1", "--json", str(out), "--no-progress"]
    )
    assert time.monotonic() - started < 15  # a hang guard: ray.init retried such an address for minutes
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and f"--ray-address '{address}': no Ray cluster answers there" in err[0]
    assert not out.exists()


def test_work_beyond_the_bound_is_refused_with_its_estimate(tmp_path, capsys):
    from pile_drake.control.planning import candidates_per_decision

    out = tmp_path / "s.json"
    assert main(["sweep", "--seeds", "0-99999", "--json", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "100,000 runs of 30 pushes" in err and "about " in err and "--accept-cost" in err
    assert main(["run", "--horizon", "10", "--beam", "1000", "--pushes", "1", "--json", str(out)]) == 2
    err = capsys.readouterr().err
    assert f"{candidates_per_decision(10, 1000, 3240):,} candidate pushes scored per decision" in err
    assert "--accept-cost" in err
    assert not list(tmp_path.iterdir())


def test_accept_cost_lets_the_work_start(tmp_path, capsys, monkeypatch):
    from pile_drake.cli import costs

    monkeypatch.setattr(costs, "BOUND_SECONDS", 0.0)  # any sweep is beyond it now
    monkeypatch.setattr(costs, "ANNOUNCE_SECONDS", 0.0)
    out = tmp_path / "s.json"
    argv = ["sweep", "--seeds", "0", "--pushes", "1", "--carrots", "20", "--json", str(out), "--no-progress"]
    assert main(argv) == 2 and "give --accept-cost" in capsys.readouterr().err and not out.exists()
    assert main([*argv, "--accept-cost"]) == 0
    printed = capsys.readouterr().out.splitlines()
    assert printed[0].startswith("sweep: 1 model x 1 target x 1 seed = 1 run of 1 push (1 push); about ")
    assert len(json.loads(out.read_text())["runs"]) == 1


def test_every_option_of_every_command_says_what_it_does():
    import argparse

    from pile_drake.cli import build_parser

    def options(parser, name):
        for action in parser._actions:
            if isinstance(action, argparse._SubParsersAction):
                for sub, subparser in action.choices.items():
                    yield from options(subparser, f"{name} {sub}")
            elif not isinstance(action, argparse._HelpAction):
                yield name, action

    found = list(options(build_parser(), "pile-drake"))
    assert len(found) > 150
    silent = [f"{name} {'/'.join(a.option_strings) or a.dest}" for name, a in found if not (a.help or "").strip()]
    assert silent == []


def test_a_field_is_named_by_the_flag_that_set_it_and_only_then():
    import argparse

    from pile_drake.cli.checks import name_flags

    given = argparse.Namespace(carrots=0, horizon=None, seed=3, func=None)
    assert name_flags("PileParams.count must be in [1, 2000], got 0", given) == "--carrots must be in [1, 2000], got 0"
    # the horizon came from the scenario file, not a flag: its field stays named as it is
    assert name_flags("BeamSearch.horizon must be in [1, 10]", given) == "BeamSearch.horizon must be in [1, 10]"
    assert name_flags("ClosedLoopScenario.seed and model_v1.5.npz", given) == "--seed and model_v1.5.npz"
