"""The command line: --help with an example for every subcommand, one-line failures, time-outs,
and `python -m gcs_scripts`."""

from __future__ import annotations

import io
import socket
import subprocess
import sys
from pathlib import Path

import pytest

from gcs_scripts import link
from gcs_scripts.__main__ import main
from gcs_scripts.progress import progress_line

ROOT = Path(__file__).resolve().parents[2]

SUBCOMMANDS = [
    ["mission", "upload"], ["mission", "download"], ["mission", "clear"], ["mission", "show"],
    ["mission", "convert"],
    ["param", "show"], ["param", "get"], ["param", "set"], ["param", "save"], ["param", "load"],
    ["arm"], ["disarm"], ["mode"], ["start"], ["pause"], ["resume"], ["surface"], ["depth"],
    ["attitude"], ["monitor"], ["plot"], ["log", "export"],
    ["generate", "sawtooth"], ["generate", "depth-steps"], ["generate", "yaw"],
]


@pytest.mark.parametrize("words", SUBCOMMANDS, ids=" ".join)
def test_every_subcommand_has_help_with_an_example_and_the_link_options(
        words: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exited:
        main([*words, "--help"])
    assert exited.value.code == 0
    text = capsys.readouterr().out
    assert "example: reefglider-gcs " + words[0] in text
    for option in ("--connect", "--timeout", "--source-system", "udpin:0.0.0.0:14550"):
        assert option in text


def _unused_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class _SteppingClock:
    """A monotonic clock that moves 50 ms at every reading, so that a wait is measured on it
    and not on the machine's (loaded) wall clock."""

    STEP_S = 0.05

    def __init__(self) -> None:
        self.t_s = 1000.0

    def monotonic(self) -> float:
        self.t_s += self.STEP_S
        return self.t_s


@pytest.mark.parametrize("words", [["arm"], ["mission", "clear"], ["param", "show"],
                                   ["monitor", "--once"], ["depth", "0.5"]], ids=" ".join)
@pytest.mark.parametrize("mode", ["udpout", "udpin"])
def test_nothing_listening_times_out_with_one_line(
        words: list[str], mode: str, capsys: pytest.CaptureFixture[str],
        monkeypatch: pytest.MonkeyPatch) -> None:
    url = f"{mode}:127.0.0.1:{_unused_udp_port()}"
    clock = _SteppingClock()
    monkeypatch.setattr(link, "time", clock)
    start_s = clock.t_s
    assert main([*words, "--connect", url, "--timeout", "0.2"]) == 1
    waited_s = clock.t_s - start_s
    assert 0.2 <= waited_s <= 0.2 + 4 * clock.STEP_S, "gives up at its deadline, not later"
    err = capsys.readouterr().err
    assert err == f"reefglider-gcs: no vehicle heartbeat on {url} within 0.2 s\n"


def test_bad_input_is_one_line_and_exit_1(tmp_path: Path,
                                          capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "m.toml"
    bad.write_text("[[step]]\ndepth_m = -1\n")
    assert main(["mission", "upload", str(bad), "--timeout", "0.2"]) == 1
    assert capsys.readouterr().err == (
        f"reefglider-gcs: {bad}: line 2: depth_m is positive down from the surface and must "
        "be >= 0\n")
    assert main(["mode", "HOVER", "--timeout", "0.2"]) == 1
    assert "unknown mode HOVER" in capsys.readouterr().err
    assert main(["generate", "sawtooth", "--top", "1", "--bottom", "0.5", "--angle", "10",
                 "-o", str(tmp_path / "s.plan")]) == 1
    assert "top < bottom" in capsys.readouterr().err
    assert not (tmp_path / "s.plan").exists()


def test_command_line_mistakes_exit_2() -> None:
    with pytest.raises(SystemExit) as exited:
        main(["attitude", "0"])
    assert exited.value.code == 2


def test_generate_then_show_and_convert(tmp_path: Path,
                                        capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "y.waypoints"
    assert main(["generate", "yaw", "--turn", "-45", "--depth", "0.5", "-o", str(out)]) == 0
    assert main(["mission", "convert", str(out), str(tmp_path / "y.toml")]) == 0
    assert main(["mission", "show", str(tmp_path / "y.toml")]) == 0
    shown = capsys.readouterr().out
    assert "4 items in" in shown
    assert "MAV_CMD_CONDITION_YAW" in shown and "p1=45, p3=-1, p4=1" in shown
    assert "(turn -45 deg (+ clockwise))" in shown and "(hold 0.5 m for 30 s)" in shown


def test_runs_as_python_dash_m() -> None:
    done = subprocess.run([sys.executable, "-m", "gcs_scripts", "mission", "show",
                           str(ROOT / "missions" / "yaw.toml")], cwd=ROOT, capture_output=True,
                          text=True, timeout=60, check=False)
    assert done.returncode == 0, done.stderr
    assert done.stdout.startswith("4 items in")


def test_a_refused_tcp_connection_fails_at_once(capsys: pytest.CaptureFixture[str],
                                                monkeypatch: pytest.MonkeyPatch) -> None:
    clock = _SteppingClock()
    monkeypatch.setattr(link, "time", clock)
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]  # bound, not listening: connections are refused
        start_s = clock.t_s
        assert main(["arm", "--connect", f"tcp:127.0.0.1:{port}", "--timeout", "5"]) == 1
    assert clock.t_s - start_s < 1.0, "no waiting for the 5 s time-out"
    assert "cannot open tcp:127.0.0.1:" in capsys.readouterr().err


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_on_a_terminal_a_stopped_transfer_still_ends_its_progress_line() -> None:
    out = _Terminal()
    with pytest.raises(RuntimeError), progress_line("uploading item", stream=out) as progress:
        progress(1, 3)
        progress(2, 3)
        raise RuntimeError("vehicle refused item 1")
    assert out.getvalue() == "\ruploading item 1/3\ruploading item 2/3\n"
    out = _Terminal()
    with progress_line("downloading item", stream=out) as progress:
        progress(3, 3)
    assert out.getvalue() == "\rdownloading item 3/3\n"


def test_off_a_terminal_progress_is_one_line_per_step() -> None:
    out = io.StringIO()
    with progress_line("uploading item", stream=out) as progress:
        for done in range(1, 4):
            progress(done, 3)
    assert out.getvalue() == "uploading item 1/3\nuploading item 2/3\nuploading item 3/3\n"
    out = io.StringIO()
    with progress_line("downloading", "bytes", steps=4, stream=out) as progress:
        for done in range(0, 1001, 50):
            progress(done, 1000)
    assert out.getvalue().splitlines() == [f"downloading {n}/1000 bytes"
                                           for n in (0, 250, 500, 750, 1000)]
