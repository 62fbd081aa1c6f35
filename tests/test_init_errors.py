"""Bad inputs to `yadecal init`: each one line, exit 2, and nothing written (issue 44)."""

from __future__ import annotations

from pathlib import Path

import pytest
from click.testing import CliRunner

from tests.conftest import ROOT
from tests.init_sheets import line_sheet
from yadecal.cli import main

SIEVE = ROOT / "campaigns/lab_example/sieve.csv"


def _one_stress(tmp: Path) -> Path:
    path = tmp / "one.csv"
    path.write_text("normal_stress_pa,peak_shear_stress_pa\n1e4,5000\n1e4,5100\n1e4,4900\n")
    return path


def _write(name: str, text: str):
    def make(tmp: Path) -> Path:
        path = tmp / name
        path.write_text(text)
        return path
    return make


def _good(tmp: Path) -> Path:
    return line_sheet(tmp / "lab.csv", 25.0, 3000.0)


CASES = {  # name: (lab maker, extra arguments, what the line names)
    "missing lab file": (lambda t: t / "absent.csv", [], "--lab"),
    "lab is a directory": (lambda t: t, [], "--lab"),
    "not a lab sheet": (_write("x.csv", "a,b\n1,2\n"), [], "--lab"),
    "a sheet with one stress": (_one_stress, [], "one normal stress"),
    "a cell that is not a number": (_write("n.csv", "normal_stress_pa,peak_shear_stress_pa\n"
                                           "1e4,abc\n2e4,9000\n3e4,12000\n"), [], "row 2"),
    "two tests": (_write("two.csv", "normal_stress_pa,peak_shear_stress_pa\n1e4,5000\n"
                                    "2e4,9000\n"), [], "--lab"),
    "missing sieve": (_good, ["--sieve", "absent.csv"], "--sieve"),
    "sieve without its header": (_good, ["--sieve", "SIEVE_BAD"], "--sieve"),
    "budget too small at any scale": (_good, ["--particles", "100"], "--particles"),
    "budget too small in the lab cell": (_good, ["--sieve", SIEVE, "--length", "0.1",
                                                 "--width", "0.1", "--height", "0.03",
                                                 "--particles", "2000"], "--particles"),
    "sieve too large for the lab cell": (_good, ["--sieve", SIEVE, "--length", "0.008",
                                                 "--width", "0.008", "--height", "0.004"],
                                         "--sieve"),
    "circular without diameter": (_good, ["--cell", "circular", "--height", "0.02"],
                                  "--diameter"),
    "rectangular with length only": (_good, ["--length", "0.05"], "--width"),
    "rectangular with a diameter": (_good, ["--diameter", "0.05"], "--diameter"),
    "lower height on a rectangular box": (_good, ["--length", "0.05", "--width", "0.05",
                                                  "--height", "0.03", "--lower-height", "0.01"],
                                          "--lower-height"),
    "annular with its inner diameter only": (_good, ["--cell", "annular", "--inner-diameter",
                                                      "0.01"], "--outer-diameter"),
    "annular without its height": (_good, ["--cell", "annular", "--inner-diameter", "0.01",
                                           "--outer-diameter", "0.05"], "--height"),
    "annular inner wall outside the outer": (_good, ["--cell", "annular", "--inner-diameter",
                                                     "0.06", "--outer-diameter", "0.05",
                                                     "--height", "0.02"], "--inner-diameter"),
    "annular walls of one diameter": (_good, ["--cell", "annular", "--inner-diameter", "0.05",
                                              "--outer-diameter", "0.05", "--height", "0.02"],
                                      "--inner-diameter"),
    "annular with a length": (_good, ["--cell", "annular", "--length", "0.05"], "--length"),
    "an inner diameter on a rectangular box": (_good, ["--inner-diameter", "0.01"],
                                               "--inner-diameter"),
    "lower height on the annular cell": (_good, ["--cell", "annular", "--inner-diameter",
                                                 "0.01", "--outer-diameter", "0.05",
                                                 "--height", "0.02", "--lower-height", "0.01"],
                                         "--lower-height"),
    "budget too small for the smallest annulus": (_good, ["--cell", "annular", "--particles",
                                                          "2000"], "--particles"),
    "outer diameter not finite": (_good, ["--cell", "annular", "--inner-diameter", "0.01",
                                          "--outer-diameter", "nan", "--height", "0.02"],
                                  "--outer-diameter"),
    "first look below the least the config accepts": (_good, ["--particles", "100",
                                                              "--first-look"], "--particles"),
    "first look at an annulus below its least": (_good, ["--cell", "annular", "--particles",
                                                         "400", "--first-look"], "--particles"),
    "first look in a lab cell too small for the budget": (_good, [
        "--sieve", SIEVE, "--length", "0.1", "--width", "0.1", "--height", "0.03",
        "--particles", "300", "--first-look"], "--particles"),
    "first look with a sieve too large for the lab cell": (_good, [
        "--sieve", SIEVE, "--length", "0.004", "--width", "0.004", "--height", "0.003",
        "--first-look"], "--sieve"),
    "unknown cell kind": (_good, ["--cell", "hexagonal"], "--cell"),
    "zero particles": (_good, ["--particles", "0"], "--particles"),
    "zero cores": (_good, ["--cores", "0"], "--cores"),
    "hours not a number": (_good, ["--hours", "nan"], "--hours"),
    "negative hours": (_good, ["--hours", "-1"], "--hours"),
    "length not finite": (_good, ["--length", "inf", "--width", "0.05", "--height", "0.03"],
                          "--length"),
    "length of a kilometre": (_good, ["--length", "1000", "--width", "0.05", "--height",
                                      "0.03"], "--length"),
    "output in a missing directory": (_good, ["--output", "no/such/dir/config.toml"],
                                      "--output"),
}


@pytest.mark.parametrize("name", CASES)
def test_a_bad_input_is_one_line_exit_2_and_nothing_written(name, tmp_path, monkeypatch):
    make, extra, named = CASES[name]
    work = tmp_path / "work"
    work.mkdir()
    lab = make(work)
    bad_sieve = work / "bad_sieve.csv"
    bad_sieve.write_text("size,passing\n0.001,1\n")
    extra = [str(bad_sieve) if arg == "SIEVE_BAD" else str(arg) for arg in extra]
    monkeypatch.chdir(work)
    before = sorted(work.rglob("*"))
    args = ["init", "--lab", str(lab), "--cores", "2", *extra]
    if "--output" not in extra:
        args += ["--output", str(work / "config.toml")]
    result = CliRunner().invoke(main, args)
    assert result.exit_code == 2, result.output
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in result.output, result.output
    assert named in lines[0], lines[0]
    assert sorted(work.rglob("*")) == before


def test_an_existing_config_is_refused_without_force(tmp_path):
    lab = _good(tmp_path)
    out = tmp_path / "config.toml"
    out.write_text("mine")
    result = CliRunner().invoke(main, ["init", "--lab", str(lab), "--output", str(out)])
    assert result.exit_code == 2
    assert "--force" in result.output.strip() and len(result.output.strip().splitlines()) == 1
    assert out.read_text() == "mine"
