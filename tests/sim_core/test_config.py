"""Scenario models: non-physical values, oversized documents and bad files are refused with a
message naming the field (never a RecursionError, a hang or a traceback)."""

from __future__ import annotations

import os

import pytest

from sim_core import config
from sim_core.config import ScenarioError, load_scenario, scenario_from_dict, scenario_from_yaml

S3 = [[0.0, 0.0, 0.2], [0.07, 0.0, 0.5], [0.2, 0.05, 0.8]]


def refused(data: dict, *words: str) -> str:
    with pytest.raises(ScenarioError) as exc:
        scenario_from_dict(data)
    msg = str(exc.value)
    for w in words:
        assert w in msg, msg
    return msg


@pytest.mark.parametrize(
    ("section", "field", "value"),
    [
        ("bha", "l1_m", 5.0e-324),  # the DLS would be infinite
        ("bha", "l2_m", 0.0),
        ("bha", "l1_m", 1.0e9),
        ("bha", "bent_angle_deg", 90.0),
        ("rig", "k_wc_n_m", 1.0e300),
        ("rop", "nominal_m_s", 5.0),
        ("noise", "acc_bias", float("nan")),
        ("noise", "w_pos", float("inf")),
        ("operation", "survey_interval_m", 1.0e-300),  # a survey every tick, forever
        ("path", "nmpc_step_m", 1.0e-9),
        ("path", "samples", 10**7),
        ("controller", "slide_cycle_m", 1.0e-12),
    ],
)
def test_non_physical_values_refused(section, field, value):
    refused({"targets": S3, section: {field: value}}, f"{section}.{field}")


@pytest.mark.parametrize(
    ("field", "value"),
    [("dt_s", 1.0e-9), ("max_sim_time_s", 1.0e12), ("seed", -1), ("seed", 2**64)],
)
def test_run_settings_bounded(field, value):
    refused({"targets": S3, field: value}, field)


def test_gains_bounded():
    refused({"targets": S3, "controller": {"orientation": {"kp": 1e300, "ki": 0, "kd": 0}}}, "kp")


def test_counts_and_lengths_bounded():
    many = [[0.0, 0.0, 0.11 + 0.001 * k] for k in range(config.MAX_TARGETS + 1)]
    refused({"targets": many, "envelope": {"enforce": False}}, "targets", "20")
    refused({"targets": S3, "name": "x" * 201}, "name")
    refused({"targets": S3, "name": ""}, "name")
    refused({"targets": S3, "description": "d" * 10_001}, "description")
    refused({"targets": S3, "bha": {"bent_angles_available_deg": [5.0] * 21}}, "bent_angles")
    refused({"targets": S3, "events": [{"action": "jam", "at_time_s": 1.0}] * 101}, "events")
    ok = scenario_from_dict({"targets": S3, "name": "n" * 200, "description": "d" * 10_000})
    assert len(ok.description) == 10_000


def test_target_coordinates_bounded_and_numbered_from_one():
    refused({"targets": [[0.0, 0.0, 0.2], [1e6, 0.0, 0.5]]}, "target 2")
    refused({"targets": [[0.0, 0.0, -0.2]], "envelope": {"enforce": False}}, "target 1", "depth")
    msg = refused({"targets": [[0.0, "a", 0.2]]}, "target 1 y")
    assert "targets.0" not in msg
    msg = refused({"targets": [[0.5, 0.0, 0.2]]}, "targets:", "target 1", "envelope")
    assert "(top level)" not in msg and "targets[0]" not in msg


def test_bundled_scenarios_still_load():
    from pathlib import Path

    for p in sorted((Path(__file__).resolve().parents[2] / "scenarios").glob("*.yaml")):
        load_scenario(p)


def test_deep_nesting_is_a_clear_error():
    for text in ("[" * 2000 + "]" * 2000, "targets: " + "[" * 100 + "]" * 100):
        with pytest.raises(ScenarioError, match="nested too deeply"):
            scenario_from_yaml(text)
    deep: list = []
    for _ in range(5000):
        deep = [deep]
    with pytest.raises(ScenarioError, match="nested too deeply"):
        scenario_from_dict({"targets": deep})


def test_alias_bomb_stops_early():
    lines = ["a0: &a0 [x, x, x, x, x, x, x, x, x, x]"]
    for k in range(1, 9):
        refs = ", ".join([f"*a{k - 1}"] * 10)
        lines.append(f"a{k}: &a{k} [{refs}]")
    lines.append("targets: [[0, 0, 0.2]]")
    with pytest.raises(ScenarioError, match="too large"):
        scenario_from_yaml("\n".join(lines))


def test_bad_files(tmp_path):
    with pytest.raises(ScenarioError, match="is a directory"):
        load_scenario(tmp_path)
    latin = tmp_path / "latin1.yaml"
    latin.write_bytes(
        "name: Bohrloch Nr. 1 – Süd\ntargets: [[0, 0, 0.3]]\n".encode("latin-1", "replace")
    )
    with pytest.raises(ScenarioError, match="not UTF-8"):
        load_scenario(latin)
    big = tmp_path / "big.yaml"
    big.write_text("targets: [[0, 0, 0.3]]\ndescription: " + "x" * 2_000_000 + "\n")
    with pytest.raises(ScenarioError, match="too large"):
        load_scenario(big)
    with pytest.raises(ScenarioError, match="not found"):
        load_scenario(tmp_path / "missing.yaml")


def test_unreadable_file(tmp_path, monkeypatch):
    p = tmp_path / "secret.yaml"
    p.write_text("targets: [[0, 0, 0.3]]\n")
    p.chmod(0)
    if os.geteuid() == 0:  # root reads any file: make the read fail as it does for a user

        def denied(self):
            raise PermissionError(13, "Permission denied", str(self))

        monkeypatch.setattr(type(p), "read_bytes", denied)
    with pytest.raises(ScenarioError, match="cannot be read .Permission denied"):
        load_scenario(p)


def test_updated_scenario_validates():
    sc = scenario_from_dict({"targets": S3})
    assert config.updated_scenario(sc, {"seed": 7}).seed == 7
    assert config.updated_scenario(sc, {"bha": {"bent_angle_deg": 4.0}}).bha.l1_m == sc.bha.l1_m
    with pytest.raises(ScenarioError, match="seed"):
        config.updated_scenario(sc, {"seed": -1})
