"""Files the user names (pile_drake.util.files): a suffix the user wrote is never cut or
replaced; models with dots in their names save and load as themselves."""

from pathlib import Path

import numpy as np
import pytest
import scipy.sparse as sp

from pile_drake.foresight.object_centric import ObjectCentricModel
from pile_drake.foresight.switched_linear.model import SwitchedLinearModel
from pile_drake.pile.board import Board
from pile_drake.util.files import format_path, missing_file_message, sibling_path


def test_a_suffix_is_appended_never_replaced():
    assert format_path("model_v1.5", ".npz") == Path("model_v1.5.npz")
    assert format_path("dir.v2/model", ".npz") == Path("dir.v2/model.npz")
    assert format_path("model.npz", ".npz") == Path("model.npz")
    assert sibling_path("model_v1.5", ".npz", ".json") == Path("model_v1.5.json")
    assert sibling_path("t_lr0.01_bin3.safetensors", ".safetensors", ".json") == Path("t_lr0.01_bin3.json")


def test_a_missing_file_is_named_as_given_with_the_true_cause(tmp_path):
    missing = str(tmp_path / "model_v1.5")
    message = missing_file_message("model", missing, format_path(missing, ".npz"))
    assert message == f"model {missing!r} does not exist (nor {missing + '.npz'!r})"
    # a file that exists but is of another format, and a folder, are not "missing"
    message = missing_file_message("object-centric model", "/etc/passwd", format_path("/etc/passwd", ".json"))
    assert (
        message
        == "'/etc/passwd' is not an object-centric model file: one ends in .json (and '/etc/passwd.json' does not exist)"
    )
    assert (
        missing_file_message("target mask", str(tmp_path), tmp_path)
        == f"target mask {str(tmp_path)!r} is a folder, not a file"
    )


def test_a_model_file_of_another_kind_is_named_for_what_it_is(tmp_path):
    from pile_drake.foresight.dvf import load_dvf_model

    identity_model().save(tmp_path / "model_v1.5")
    with pytest.raises(
        FileNotFoundError, match=r"'.*model_v1.5.npz' is not a DVF-Affine index file: one ends in .json"
    ):
        load_dvf_model("dvf-affine", tmp_path / "model_v1.5.npz")
    with pytest.raises(ValueError, match="is not a DVF-Affine index .*it is the sidecar of a switched-linear model"):
        load_dvf_model("dvf-affine", tmp_path / "model_v1.5")
    with pytest.raises(FileNotFoundError, match="is not an object-centric model file"):
        ObjectCentricModel.load(tmp_path / "model_v1.5.npz")


def identity_model(n=8):
    eye = sp.identity(n * n, format="csr", dtype=np.float32)
    return SwitchedLinearModel([eye, eye], [0.1, 0.2], Board(), n)


def test_a_dotted_model_name_does_not_overwrite_its_neighbour(tmp_path):
    first, _ = identity_model().save(tmp_path / "model_v1")
    before = first.read_bytes()
    second, sidecar = identity_model().save(tmp_path / "model_v1.5")
    assert second.name == "model_v1.5.npz" and sidecar.name == "model_v1.5.json"
    assert first.read_bytes() == before  # model_v1.npz untouched
    assert SwitchedLinearModel.load(tmp_path / "model_v1.5").resolution == 8


def test_loading_a_dotted_name_that_does_not_exist_never_loads_another(tmp_path):
    identity_model().save(tmp_path / "model_v1")
    with pytest.raises(FileNotFoundError, match=r"'.*model_v1\.5' does not exist \(nor '.*model_v1\.5\.npz'\)"):
        SwitchedLinearModel.load(tmp_path / "model_v1.5")


def test_an_object_centric_model_keeps_its_dotted_name(tmp_path):
    model = ObjectCentricModel([0.1, 0.2], [0.02, 0.03], Board(), 8, 0.08)
    path = model.save(tmp_path / "oc_0.5")
    assert path.name == "oc_0.5.json"
    assert ObjectCentricModel.load(tmp_path / "oc_0.5").resolution == 8


def test_a_model_of_nan_weights_with_a_valid_checksum_is_refused(tmp_path):
    nan = sp.csr_matrix(np.full((64, 64), np.nan, np.float32))
    SwitchedLinearModel([nan, nan], [0.1, 0.2], Board(), 8).save(tmp_path / "nan")
    with pytest.raises(ValueError, match="non-finite weights .* length bin 0"):
        SwitchedLinearModel.load(tmp_path / "nan")


def test_a_target_that_covers_the_whole_board_is_refused():
    from pile_drake.task.targets import TargetSet

    with pytest.raises(ValueError, match="covers the whole board"):
        TargetSet.from_mask(np.ones((64, 64)), Board(), "all")


def test_a_full_disk_names_the_file_asked_for_and_leaves_no_temporary(tmp_path):
    import errno

    from pile_drake.util.files import atomic_path

    target = tmp_path / "result.json"
    with pytest.raises(OSError) as err:
        with atomic_path(target) as tmp:
            tmp.write_text("half")
            raise OSError(errno.ENOSPC, "No space left on device", str(tmp))
    assert err.value.errno == errno.ENOSPC and err.value.filename == str(target)
    assert list(tmp_path.iterdir()) == []


def test_a_full_disk_mid_run_is_exit_2_with_one_line(tmp_path, monkeypatch, capsys):
    import errno

    from pile_drake.cli import main
    from pile_drake.visualization import figures

    def full(images, path, *args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device", str(path))

    monkeypatch.setattr(figures, "save_image_sequence", full)
    out = tmp_path / "seq.png"
    code = main(["run", "--model", "identity", "--pushes", "1", "--no-progress", "--images", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and err == [
        f"pile-drake: error: no space left on the device writing {str(out)!r}; nothing half-written was left: "
        "free space and run the same command again"
    ]


def test_a_pipe_or_device_is_written_to_not_replaced(tmp_path):
    import os
    import stat
    import threading

    from pile_drake.util.files import atomic_write_json

    fifo = tmp_path / "result.fifo"  # as --json /dev/stdout is: renaming over it would replace it
    os.mkfifo(fifo)
    got = []
    reader = threading.Thread(target=lambda: got.append(fifo.read_text()))
    reader.start()
    atomic_write_json(fifo, {"pushes": 2})
    reader.join(timeout=10)
    assert got == ['{\n  "pushes": 2\n}'] and stat.S_ISFIFO(fifo.stat().st_mode)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["result.fifo"]
