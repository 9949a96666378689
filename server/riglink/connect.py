"""The link for a rig URL: opc.tcp:// (OPC UA), wits0:// or serial:// (WITS0), ws:// or udp:// (JSON)."""

from __future__ import annotations

from server.riglink.link import RigLink
from server.riglink.mapping import RigMapping
from sim_core.config import Scenario
from sim_core.model import ModelParams
from sim_core.sensors import magnetic_reference_c

SCHEMES = ("opc.tcp://", "wits0://", "serial://", "ws://", "wss://", "udp://")


def open_link(
    url: str, scenario: Scenario, mapping: RigMapping | None = None, control: bool = False
) -> RigLink:
    """The link for a rig URL (not started); ValueError names an unknown scheme."""
    p = ModelParams.from_scenario(scenario)
    nz = scenario.noise
    kw = dict(
        k_wc_n_m=p.k_wc_n_m,
        k_hm_m_s_per_rpm=p.k_hm_m_s_per_rpm,
        mag_ref_c=magnetic_reference_c(nz.magnetic_dip_deg, nz.magnetic_declination_deg),
        control=control,
    )
    if url.startswith("opc.tcp://"):
        from server.riglink.opcua import OpcUaLink

        return OpcUaLink(url, mapping, **kw)
    if url.startswith(("wits0://", "serial://")):
        from server.riglink.wits0 import Wits0Link

        return Wits0Link(url, mapping, **kw)
    if url.startswith(("ws://", "wss://", "udp://")):
        from server.riglink.jsonlines import JsonLink

        return JsonLink(url, mapping, **kw)
    raise ValueError(f"--rig {url}: unknown scheme (use one of {', '.join(SCHEMES)})")
