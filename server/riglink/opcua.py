"""OPC UA with D-WIS names (asyncua): the link browses, maps by name and unit, and subscribes.

The Drillbotics virtual track's plant is an OPC UA server with D-WIS-named nodes; a client must
not hard-code node IDs. So the link, at every (re)connection:
1. browses the address space from Objects (every namespace but 0), collecting the numeric
   Variables with their browse path, EngineeringUnits and access level;
2. maps each twin signal (`signals.SIGNALS`) to the node whose browse name is the signal's D-WIS
   name (or the name in the user's mapping file) and whose unit converts to the signal's
   (a node of another dimension — a decoy, or a temperature called WOB — is skipped); several
   candidates left → pick with `paths` in the mapping file; a required signal not found is a
   MappingError that names it;
3. checks access: measured signals readable, set-points writable when control is enabled
   (otherwise nothing is ever written: the interop check is read-only);
4. subscribes (no polling) with a data-change trigger on status, value and source timestamp,
   so every published sample arrives even when a value repeats. Notifications that carry the
   same source timestamp form one sample; a sample is complete when every subscribed signal has
   reported, or 0.3 s after its first value (signals that did not report keep their last value).

`OpcUaRigServer` is the emulator's plant: Objects/DrillingRig/{Surface, Downhole, SetPoints}
with one Double variable per signal, EngineeringUnits from the mapping's wire units, every
sample written with its source timestamp. Its layout options (numeric node IDs, another
namespace index, extra and decoy nodes, omitted signals) let tests prove the client maps by name.
"""

from __future__ import annotations

import asyncio
import contextlib
import datetime as dt
import logging
import time
from dataclasses import dataclass

from asyncua import Client, Server, ua

from server.riglink.link import RigLink
from server.riglink.mapping import MappingError, RigMapping, unit_factor
from server.riglink.signals import ANGLES, RAW_IMU, SETPOINTS, SIGNALS, canonical_unit
from sim_core.units import same_dimension

log = logging.getLogger("drilltwin.riglink.opcua")
for _name in ("asyncua", "asyncua.server", "asyncua.client"):
    logging.getLogger(_name).setLevel(logging.CRITICAL)  # its reconnect noise; status says it

GROUP_TIMEOUT_S = 0.3
PUBLISH_MS = 20
UTC = dt.UTC
MAX_NODES = 5000


@dataclass
class NodeInfo:
    path: str
    name: str
    node: object  # asyncua Node
    unit: str | None  # EngineeringUnits display name, None when the node has none
    readable: bool
    writable: bool
    numeric: bool


async def _eu(node) -> str | None:
    try:
        prop = await node.get_child("0:EngineeringUnits")
        eu = await prop.read_value()
    except Exception:
        return None
    text = getattr(getattr(eu, "DisplayName", None), "Text", None)
    return text or None


async def browse(client: Client) -> list[NodeInfo]:
    """Every Variable below Objects outside namespace 0, with path, unit and access."""
    out: list[NodeInfo] = []
    todo = [(client.nodes.objects, "")]
    seen = 0
    while todo and seen < MAX_NODES:
        node, path = todo.pop(0)
        for ch in await node.get_children():
            seen += 1
            if ch.nodeid.NamespaceIndex == 0:
                continue
            bn = await ch.read_browse_name()
            nc = await ch.read_node_class()
            p = f"{path}/{bn.Name}"
            if nc == ua.NodeClass.Object:
                todo.append((ch, p))
            elif nc == ua.NodeClass.Variable:
                access = (await ch.read_attribute(ua.AttributeIds.UserAccessLevel)).Value.Value
                try:
                    v = await ch.read_value()
                except Exception:
                    v = None
                numeric = isinstance(v, (int, float)) and not isinstance(v, bool)
                out.append(
                    NodeInfo(
                        p, bn.Name, ch, await _eu(ch), bool(access & 1), bool(access & 2), numeric
                    )
                )
    return out


def resolve(
    catalog: list[NodeInfo], mapping: RigMapping, control: bool
) -> dict[str, tuple[NodeInfo, str]]:
    """Twin signal → (node, unit); MappingError naming a required signal that cannot be mapped."""
    out: dict[str, tuple[NodeInfo, str]] = {}
    problems: list[str] = []
    for sig, spec in SIGNALS.items():
        needed = sig in mapping.required_signals() or (spec.setpoint and control)
        if spec.setpoint and not control:
            needed = False
        name = mapping.rig_name(sig)
        cands = [c for c in catalog if c.name.lower() == name.lower()]
        if sig in mapping.paths:
            cands = [c for c in cands if mapping.paths[sig] in c.path]
        good, skipped = [], []
        for c in cands:
            unit = canonical_unit(c.unit) if c.unit else mapping.unit(sig)
            if not c.numeric:
                skipped.append(f"{c.path} (not a number)")
            elif not same_dimension(unit, spec.si_unit):
                skipped.append(f"{c.path} (unit {c.unit or unit}, not one of {spec.si_unit})")
            else:
                good.append((c, unit))
        if len(good) > 1:
            paths = ", ".join(c.path for c, _ in good)
            problems.append(
                f"{sig}: several nodes named '{name}' ({paths}); set paths.{sig} in the mapping file"
            )
            continue
        if not good:
            if needed:
                extra = f" (skipped: {'; '.join(skipped)})" if skipped else ""
                problems.append(
                    f"{sig}: no node named '{name}' with a unit of {spec.si_unit}{extra}"
                )
            continue
        node, unit = good[0]
        if not spec.setpoint and not node.readable and needed:
            problems.append(f"{sig}: node {node.path} is not readable")
            continue
        if spec.setpoint and control and not node.writable:
            problems.append(f"{sig}: node {node.path} is not writable (control was asked for)")
            continue
        out[sig] = (node, unit)
    if problems:
        raise MappingError("OPC UA rig cannot be mapped: " + "; ".join(problems))
    return out


class OpcUaLink(RigLink):
    """A D-WIS OPC UA rig (`opc.tcp://host:port/path`), read-only unless control is enabled."""

    protocol = "opcua"

    def __init__(self, url: str, mapping: RigMapping | None = None, **kw):
        super().__init__(url, mapping, **kw)
        self._reset_groups()
        self._setpoint_nodes: dict[str, tuple[object, float]] = {}

    def _reset_groups(self) -> None:
        self._by_handle: dict[int, tuple[str, float]] = {}
        self._groups: dict[dt.datetime, tuple[float, dict[str, float]]] = {}  # ts → (born, values)
        self._carry: dict[str, float] = {}
        self._warm = False
        self._last_ts: dt.datetime | None = None  # newest sample time put together
        self._late: set[dt.datetime] = set()  # older times seen again since

    # subscription handler (asyncua calls it on this link's loop). A publish response lists each
    # item's queued values in turn, so samples are put together by source timestamp.
    def datachange_notification(self, node, val, data) -> None:
        item = data.monitored_item
        sig, k = self._by_handle.get(item.ClientHandle, (None, 1.0))
        if sig is None:
            return
        dv = item.Value
        ts = dv.SourceTimestamp or dv.ServerTimestamp
        good = dv.StatusCode is None or dv.StatusCode.is_good()
        try:
            v = float(val) * k if good and val is not None else float("nan")
        except (TypeError, ValueError):
            v = float("nan")
        if self._last_ts is not None and ts <= self._last_ts and ts not in self._groups:
            if ts not in self._late:  # a sample for a time already passed: the gate drops it once
                self._late.add(ts)
                self._accept(_seconds(ts), {**self._carry, sig: v})
            return
        born, group = self._groups.setdefault(ts, (time.monotonic(), {}))
        group[sig] = v
        if len(group) == len(self._by_handle):
            self._emit(ts)

    def status_change_notification(self, status) -> None:
        self.last_error = f"subscription status {status}"

    def _flush_old(self) -> None:
        now = time.monotonic()
        for ts, (born, _) in list(self._groups.items()):
            if now - born > GROUP_TIMEOUT_S:
                self._emit(ts)

    def _emit(self, ts: dt.datetime) -> None:
        _, group = self._groups.pop(ts)
        if self._last_ts is None or ts > self._last_ts:
            self._last_ts = ts
        if len(self._late) > 256:
            self._late.clear()
        values = {**self._carry, **group}
        if not self._warm:  # the initial values after subscribing carry each node's own time:
            self._carry = values  # wait until every signal reported, then start with the next
            self._warm = len(values) == len(self._by_handle)
            return
        if self._accept(_seconds(ts), values) is not None:
            self._carry = values

    async def _session(self) -> None:
        self._reset_groups()
        client = Client(self.url, timeout=4)
        await asyncio.wait_for(client.connect(), 6.0)
        try:
            resolved = resolve(await browse(client), self.map, self.control)
            sub = await client.create_subscription(PUBLISH_MS, self)
            requests = []
            for n, (sig, (info, unit)) in enumerate(sorted(resolved.items())):
                if SIGNALS[sig].setpoint:
                    self._setpoint_nodes[sig] = (info.node, unit_factor(unit))
                    continue
                handle = 1000 + n
                self._by_handle[handle] = (sig, unit_factor(unit))
                requests.append(_monitor_request(info.node, handle))
            for res in await sub.create_monitored_items(requests):
                if isinstance(res, ua.StatusCode):
                    res.check()
            self._connected(
                {
                    sig: f"{info.path} ({info.node.nodeid.to_string()}, {unit})"
                    for sig, (info, unit) in resolved.items()
                }
            )
            state = client.get_node(ua.ObjectIds.Server_ServerStatus_State)
            beat = time.monotonic()
            while True:
                await asyncio.sleep(0.05)
                self._flush_old()
                if time.monotonic() - beat > 1.0:
                    beat = time.monotonic()
                    await asyncio.wait_for(state.read_value(), 2.0)
        finally:
            self._setpoint_nodes = {}
            with contextlib.suppress(Exception):
                await asyncio.wait_for(client.disconnect(), 2.0)
            with contextlib.suppress(Exception):
                client.disconnect_socket()

    async def _send_setpoints(self, setpoints: dict[str, float]) -> None:
        if not self.control:
            return
        for sig, value in setpoints.items():
            if sig in self._setpoint_nodes:
                node, k = self._setpoint_nodes[sig]
                with contextlib.suppress(Exception):
                    await node.write_value(
                        ua.DataValue(ua.Variant(value / k, ua.VariantType.Double))
                    )


def _seconds(ts: dt.datetime) -> float:
    """An OPC UA DateTime (naive means UTC) → UNIX seconds."""
    return ts.replace(tzinfo=UTC).timestamp() if ts.tzinfo is None else ts.timestamp()


def _monitor_request(node, handle: int) -> ua.MonitoredItemCreateRequest:
    rv = ua.ReadValueId()
    rv.NodeId = node.nodeid
    rv.AttributeId = ua.AttributeIds.Value
    params = ua.MonitoringParameters()
    params.ClientHandle = handle
    params.SamplingInterval = 0.0
    params.QueueSize = 100
    params.DiscardOldest = True
    flt = ua.DataChangeFilter()
    flt.Trigger = ua.DataChangeTrigger.StatusValueTimestamp
    params.Filter = flt
    req = ua.MonitoredItemCreateRequest()
    req.ItemToMonitor = rv
    req.MonitoringMode = ua.MonitoringMode.Reporting
    req.RequestedParameters = params
    return req


def _eu_info(unit: str) -> ua.EUInformation:
    eu = ua.EUInformation()
    eu.NamespaceUri = "http://www.opcfoundation.org/UA/units/un/cefact"
    eu.DisplayName = ua.LocalizedText(unit)
    eu.Description = ua.LocalizedText(unit)
    return eu


class OpcUaRigServer:
    """The emulator's OPC UA plant with D-WIS-named nodes (see the module docstring)."""

    kind = "signals"
    needs_change = True  # subscribers hear a write only when value or source time changes
    GROUPS = {"Downhole": ANGLES + RAW_IMU}

    def __init__(
        self,
        mapping: RigMapping,
        host: str = "127.0.0.1",
        port: int = 4840,
        *,
        numeric_ids: bool = False,
        namespace_offset: int = 0,
        decoys: bool = False,
        omit: tuple[str, ...] = (),
        path: str = "/drilltwin/rig",
    ):
        self.map = mapping
        self.host, self.port, self.path = host, port, path
        self.numeric_ids = numeric_ids
        self.namespace_offset = namespace_offset
        self.decoys = decoys
        self.omit = omit
        self.server: Server | None = None
        self.vars: dict[str, tuple[ua.NodeId, float]] = {}
        self.idx = 0

    @property
    def url(self) -> str:
        return f"opc.tcp://{self.host}:{self.port}{self.path}"

    async def start(self) -> None:
        s = Server()
        await s.init()
        s.set_endpoint(self.url)
        s.set_server_name("drilltwin rig emulator")
        s.set_security_policy([ua.SecurityPolicyType.NoSecurity])
        for k in range(self.namespace_offset):
            await s.register_namespace(f"urn:example:other:{k}")
        self.idx = idx = await s.register_namespace("urn:drilltwin:rig")
        counter = iter(range(5000, 100000))

        def nid(name: str):
            return ua.NodeId(next(counter), idx) if self.numeric_ids else ua.NodeId(name, idx)

        rig = await s.nodes.objects.add_object(
            nid("DrillingRig"), ua.QualifiedName("DrillingRig", idx)
        )
        folders = {}
        for f in ("Surface", "Downhole", "SetPoints"):
            folders[f] = await rig.add_object(nid(f"DrillingRig.{f}"), ua.QualifiedName(f, idx))
        unserved = RAW_IMU if self.map.attitude == "angles" else ANGLES
        for sig, spec in SIGNALS.items():
            if sig in self.omit or sig in unserved:  # a tool reports angles or raw vectors
                continue
            folder = "SetPoints" if spec.setpoint else "Surface"
            for g, members in self.GROUPS.items():
                if sig in members:
                    folder = g
            unit = self.map.unit(sig)
            var = await folders[folder].add_variable(
                nid(f"DrillingRig.{folder}.{sig}"),
                ua.QualifiedName(self.map.rig_name(sig), idx),
                ua.Variant(0.0, ua.VariantType.Double),
            )
            await var.add_property(
                nid(f"DrillingRig.{folder}.{sig}.EU"),
                ua.QualifiedName("EngineeringUnits", 0),
                ua.Variant(_eu_info(unit), ua.VariantType.ExtensionObject),
            )
            if spec.setpoint:
                await var.set_writable()
            self.vars[sig] = (var.nodeid, unit_factor(unit))
        if self.decoys:
            await self._add_decoys(rig, idx, nid)
        await s.start()
        self.server = s

    async def _add_decoys(self, rig, idx: int, nid) -> None:
        """Nodes that share a D-WIS name but are not the signal, and unrelated extras."""
        sim = await rig.add_object(nid("DrillingRig.Simulator"), ua.QualifiedName("Simulator", idx))
        w = await sim.add_variable(nid("decoy.WOB"), ua.QualifiedName("WOB", idx), 21.5)
        await w.add_property(
            nid("decoy.WOB.EU"),
            ua.QualifiedName("EngineeringUnits", 0),
            ua.Variant(_eu_info("degC"), ua.VariantType.ExtensionObject),
        )  # a temperature named WOB
        await sim.add_variable(nid("decoy.BitDepth"), ua.QualifiedName("BitDepth", idx), "n/a")
        await sim.add_object(nid("decoy.SurfaceRPM"), ua.QualifiedName("SurfaceRPM", idx))
        for name, val in (("FlowRateIn", 0.0), ("SPP", 0.0), ("WOBLimit", 80.0)):
            await sim.add_variable(nid(f"extra.{name}"), ua.QualifiedName(name, idx), val)

    async def publish(self, utc_s: float, values: dict[str, float]) -> None:
        if self.server is None:
            return
        ts = dt.datetime.fromtimestamp(utc_s, tz=UTC)
        for sig, (nodeid, k) in self.vars.items():
            if sig in values and not SIGNALS[sig].setpoint:
                dv = ua.DataValue(
                    ua.Variant(float(values[sig]) / k, ua.VariantType.Double),
                    SourceTimestamp=ts,
                    ServerTimestamp=dt.datetime.now(UTC),
                )
                await self.server.write_attribute_value(nodeid, dv)

    async def read_setpoints(self) -> dict[str, float]:
        """The set-points a client wrote, SI."""
        out = {}
        for sig in SETPOINTS:
            if sig in self.vars and self.server is not None:
                nodeid, k = self.vars[sig]
                dv = await self.server.get_node(nodeid).read_data_value()
                out[sig] = float(dv.Value.Value) * k
        return out

    async def disconnect(self) -> None:
        """Drop every client: stop the server and start it again."""
        if self.server is None:
            return
        await self.server.stop()
        await asyncio.sleep(0.5)
        await self.server.start()

    async def stop(self) -> None:
        if self.server is not None:
            with contextlib.suppress(Exception):
                await self.server.stop()
            self.server = None
