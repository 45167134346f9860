import json

from pile_drake.cli import main


def test_run_writes_json_and_figures(tmp_path, capsys):
    out = tmp_path / "out.json"
    code = main(["run", "--model", "oracle", "--target", "square", "--carrots", "20", "--pushes", "2",
                 "--seed", "0", "--oracle-subset", "6", "--json", str(out), "--images", str(tmp_path / "seq.png"),
                 "--plot", str(tmp_path / "descent.png"), "--no-progress"])
    assert code == 0
    r = json.loads(out.read_text())
    assert r["carrots"] == 20 and len(r["steps"]) == 2
    assert (tmp_path / "seq.png").stat().st_size > 1000 and (tmp_path / "descent.png").stat().st_size > 1000
    assert "oracle seed 0" in capsys.readouterr().out


def test_bad_input_is_a_clear_error(tmp_path, capsys):
    assert main(["run", "--target", "hexagon", "--pushes", "1", "--no-progress"]) == 2
    assert "unknown target 'hexagon'" in capsys.readouterr().err
    assert main(["run", "--carrots", "0", "--pushes", "1", "--no-progress"]) == 2
    assert "count" in capsys.readouterr().err
    assert main(["run", "--norm", "3", "--pushes", "1", "--no-progress"]) == 2
    assert "norm" in capsys.readouterr().err
    assert not list(tmp_path.iterdir())
