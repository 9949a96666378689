"""`drilltwin serve` refuses bad input with one message and exit code 2 (no traceback)."""

from __future__ import annotations

import socket

from server.cli import main


def test_missing_scenario_file(capsys):
    assert main(["serve", "--scenario", "no-such-file.yaml", "--port", "0"]) == 2
    err = capsys.readouterr().err
    assert "no-such-file.yaml" in err and "Traceback" not in err


def test_speed_out_of_range(capsys):
    assert main(["serve", "--speed", "0", "--port", "0"]) == 2
    assert "--speed" in capsys.readouterr().err
    assert main(["serve", "--speed", "1e6", "--port", "0"]) == 2


def test_bad_scenario_names_the_field(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("targets: [[0, 0, 0.3]]\nbha: {bent_angel_deg: 5}\n")
    assert main(["serve", "--scenario", str(bad), "--port", "0"]) == 2
    assert "bha.bent_angel_deg" in capsys.readouterr().err


def test_port_in_use(capsys):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        assert main(["serve", "--port", str(port), "--viser-port", "0"]) == 2
    assert "already in use" in capsys.readouterr().err


def test_bundled_scenario_by_name(capsys):
    with socket.socket() as s:  # the scenario is found and loaded; then the busy port stops it
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        assert main(["serve", "--scenario", "s3-jam", "--port", str(port)]) == 2
    err = capsys.readouterr().err
    assert "already in use" in err and "not found" not in err
    assert main(["serve", "--scenario", "no-such-scenario", "--port", "0"]) == 2
    assert "not found" in capsys.readouterr().err
