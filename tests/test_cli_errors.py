"""Every case of tests/cli_cases.py: exit code 2, one line naming what was wrong, no
traceback, and nothing written or half-written."""

import pytest
from cli_cases import CASES, command, make_files

from pile_drake.cli import main


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    return make_files(tmp_path_factory.mktemp("cli_cases"))


def run(argv, capsys):
    try:
        code = main(argv)
    except SystemExit as stop:  # argparse's own errors
        code = stop.code
    return code, capsys.readouterr().err


def listing(folder):
    from pathlib import Path

    return sorted(str(p) for p in Path(folder).rglob("*"))


def test_there_are_at_least_forty_cases():
    assert len(CASES) >= 40 and len({c[0] for c in CASES}) == len(CASES)


@pytest.mark.parametrize("case", CASES, ids=[c[0] for c in CASES])
def test_bad_input_stops_before_any_work_with_one_line(case, files, capsys):
    import re

    folder = files["folder"].rsplit("/", 1)[0]
    before = listing(folder)
    code, err = run(command(case, files), capsys)
    lines = [line for line in err.splitlines() if line.strip() and "WARNING" not in line]
    assert code == case[2], err
    assert "Traceback" not in err
    assert len(lines) == 1 and re.search(case[3], lines[0]), err
    assert listing(folder) == before, "a failed command left files behind"


def test_a_parser_error_is_one_line_and_the_version_is_printed(capsys):
    code, err = run(["run", "--pushes", "x"], capsys)
    assert code == 2 and err.strip().splitlines() == [
        "pile-drake run: error: argument --pushes: invalid int value: 'x' (see pile-drake run --help)"
    ]
    with pytest.raises(SystemExit) as stop:
        main(["--version"])
    assert stop.value.code == 0 and capsys.readouterr().out.startswith("pile-drake ")
