"""WITS0 (Wellsite Information Transfer Specification, level 0): the ASCII records every EDR speaks.

A frame is a line `&&`, then one line per item — a 4-digit code (2-digit record, 2-digit item)
immediately followed by the value, e.g. `01083650.40` — then `!!`; lines end in CR LF (LF alone
and a lone CR are accepted too). Record 01 (time-based drilling): 0105 date (YYMMDD), 0106 time
(HHMMSS, a fraction of a second accepted), 0108 bit depth, 0110 hole depth, 0112 block position,
0113 ROP, 0114 hook load, 0116 WOB, 0118 torque, 0120 RPM. Record 07 (directional): 0705/0706
date and time, 0713 inclination, 0715 azimuth, 0716 magnetic and 0717 gravity tool face.

The parser takes bytes as they come (frames split across reads, several in one read), skips
garbage between frames and lines that are not items, ignores unknown items, and never raises.
A record-01 frame makes a sample; the record-07 values it carries (or the last ones received)
complete it. Units per signal come from the mapping (default m, m/h, kN, kN·m, rpm, deg).
"""

from __future__ import annotations

import asyncio
import calendar
import contextlib
import math
import re
import time
from dataclasses import dataclass, field

from server.riglink.link import RigLink
from server.riglink.mapping import RigMapping, unit_factor
from server.riglink.signals import SIGNALS, WITS_DATE, WITS_TIME

MAX_LINE = 256  # a longer line is garbage
ITEM = re.compile(r"^(\d{4})(.*)$")


@dataclass
class WitsFrame:
    items: dict[str, str] = field(default_factory=dict)  # code → value text (last wins)

    @property
    def records(self) -> set[str]:
        return {c[:2] for c in self.items}


class Wits0Parser:
    """Incremental WITS0 parser: `feed(bytes)` → the complete frames so far."""

    def __init__(self) -> None:
        self.buf = ""
        self.frame: WitsFrame | None = None
        self.garbage = 0  # lines outside a frame or not an item
        self.broken = 0  # frames started again before their `!!`

    def feed(self, data: bytes | str) -> list[WitsFrame]:
        text = data.decode("ascii", errors="replace") if isinstance(data, bytes) else data
        self.buf += text.replace("\r\n", "\n").replace("\r", "\n")
        out: list[WitsFrame] = []
        *lines, self.buf = self.buf.split("\n")
        if len(self.buf) > MAX_LINE:
            self.buf = ""
            self.garbage += 1
        for line in lines:
            f = self._line(line.strip())
            if f is not None:
                out.append(f)
        return out

    def _line(self, line: str) -> WitsFrame | None:
        if not line:
            return None
        if line == "&&":
            if self.frame is not None:
                self.broken += 1
            self.frame = WitsFrame()
            return None
        if line == "!!":
            f, self.frame = self.frame, None
            if f is None:
                self.garbage += 1
            return f
        m = ITEM.match(line)
        if self.frame is None or m is None or len(line) > MAX_LINE:
            self.garbage += 1
            return None
        self.frame.items[m.group(1)] = m.group(2).strip()
        return None


def format_value(x: float) -> str:
    """A number as WITS0 text (enough digits for a miniature rig's millimetres and newtons)."""
    if not math.isfinite(x):
        return "nan"
    return f"{x:.9g}"


def encode_frame(items: list[tuple[str, str]]) -> bytes:
    """(code, value text) pairs → one `&&` … `!!` frame with CR LF line ends."""
    lines = ["&&", *(f"{c}{v}" for c, v in items), "!!"]
    return ("\r\n".join(lines) + "\r\n").encode("ascii")


def wits_date_time(utc_s: float) -> tuple[str, str]:
    """UTC seconds → (YYMMDD, HHMMSS.sss)."""
    tm = time.gmtime(utc_s)
    ms = int(round((utc_s - math.floor(utc_s)) * 1000.0))
    if ms == 1000:
        tm, ms = time.gmtime(math.floor(utc_s) + 1), 0
    return time.strftime("%y%m%d", tm), time.strftime("%H%M%S", tm) + f".{ms:03d}"


def parse_date_time(date: str, tod: str) -> float | None:
    """(YYMMDD or YYYYMMDD, HHMMSS[.fff]) → UTC seconds, None if not a date and time."""
    try:
        d = date.strip()
        if len(d) == 6:
            y, mo, dd = 2000 + int(d[0:2]), int(d[2:4]), int(d[4:6])
        elif len(d) == 8:
            y, mo, dd = int(d[0:4]), int(d[4:6]), int(d[6:8])
        else:
            return None
        whole, _, frac = tod.strip().partition(".")
        if len(whole) != 6 or not whole.isdigit() or (frac and not frac.isdigit()):
            return None
        h, mi, s = int(whole[0:2]), int(whole[2:4]), int(whole[4:6])
        if not (1 <= mo <= 12 and 1 <= dd <= 31 and h < 24 and mi < 60 and s < 61):
            return None
        base = calendar.timegm((y, mo, dd, h, mi, s, 0, 0, 0))
        return base + (float("0." + frac) if frac else 0.0)
    except ValueError:
        return None


class Wits0Codec:
    """WITS0 frames ↔ SI values by D-WIS name, with the mapping's codes and units."""

    def __init__(self, mapping: RigMapping):
        self.map = mapping
        self.by_code: dict[str, tuple[str, float]] = {}
        for name, sig in SIGNALS.items():
            code = mapping.wits_code(name)
            if code is not None and not sig.setpoint:
                self.by_code[code] = (name, unit_factor(mapping.unit(name)))
        self.downhole: dict[str, float] = {}  # last record-07 values
        self.unknown = 0

    def encode(self, utc_s: float, values: dict[str, float]) -> list[bytes]:
        """SI values → a record-07 frame (if any directional values) and a record-01 frame."""
        date, tod = wits_date_time(utc_s)
        frames = []
        for rec in ("07", "01"):
            items = [(f"{rec}05", date), (f"{rec}06", tod)]
            for code, (name, k) in sorted(self.by_code.items()):
                if code[:2] == rec and name in values:
                    items.append((code, format_value(values[name] / k)))
            if len(items) > 2:
                frames.append(encode_frame(items))
        return frames

    def decode(self, frame: WitsFrame, now_utc: float) -> tuple[float, dict[str, float]] | None:
        """A frame → (rig time, SI values) when it makes a sample (record 01), else None.

        Raises ValueError for a value that is not a number (the caller counts it)."""
        values: dict[str, float] = {}
        for code, text in frame.items.items():
            if code in WITS_DATE or code in WITS_TIME:
                continue
            if code not in self.by_code:
                self.unknown += 1
                continue
            name, k = self.by_code[code]
            try:
                values[name] = float(text) * k
            except ValueError:
                raise ValueError(f"item {code} ({name}): '{text[:20]}' is not a number") from None
        records = {self._record(n) for n in values}
        if "07" in records:
            self.downhole.update({n: v for n, v in values.items() if self._record(n) == "07"})
        if "01" not in records:
            return None
        t = None
        for dc, tc in zip(WITS_DATE, WITS_TIME, strict=True):
            if dc in frame.items and tc in frame.items:
                t = parse_date_time(frame.items[dc], frame.items[tc])
                break
        merged = {**self.downhole, **values}
        return (now_utc if t is None else t), merged

    def _record(self, name: str) -> str:
        code = self.map.wits_code(name)
        return code[:2] if code else ""


class Wits0Link(RigLink):
    """WITS0 from an EDR over TCP (`wits0://host:port`) or a serial port (`serial:///dev/ttyS0?baud=9600`)."""

    protocol = "wits0"

    def __init__(self, url: str, mapping: RigMapping | None = None, **kw):
        super().__init__(url, mapping, **kw)
        if self.control:
            raise ValueError(
                f"--control: {url} is WITS0, a one-way feed; commands need opc.tcp:// or ws://"
            )
        self.codec = Wits0Codec(self.map)
        self.parser = Wits0Parser()

    def _feed(self, data: bytes) -> None:
        for frame in self.parser.feed(data):
            try:
                sample = self.codec.decode(frame, time.time())
            except ValueError:
                self.gate.unparsable("unparsable")
                continue
            if sample is not None:
                self._accept(*sample)

    async def _session(self) -> None:
        self.parser = Wits0Parser()
        if self.url.startswith("serial://"):
            await self._serial_session()
            return
        host, port = _host_port(self.url, "wits0")
        reader, writer = await asyncio.wait_for(asyncio.open_connection(host, port), 5.0)
        self._connected({n: self.map.wits_code(n) or "" for n in self.codec_names()})
        try:
            while True:
                data = await asyncio.wait_for(reader.read(65536), self.map.lost_s)
                if not data:
                    raise ConnectionError("the EDR closed the connection")
                self._feed(data)
        finally:
            writer.close()
            with contextlib.suppress(Exception):
                await writer.wait_closed()

    def codec_names(self) -> list[str]:
        return sorted(name for name, _ in self.codec.by_code.values())

    async def _serial_session(self) -> None:
        import serial  # pyserial, only for a serial port

        path, _, query = self.url.removeprefix("serial://").partition("?")
        opts = dict(p.split("=", 1) for p in query.split("&") if "=" in p)
        baud = int(opts.get("baud", "9600"))
        port = serial.Serial(path, baudrate=baud, timeout=0.2)
        self._connected({n: self.map.wits_code(n) or "" for n in self.codec_names()})
        loop = asyncio.get_running_loop()
        try:
            while True:
                data = await loop.run_in_executor(None, port.read, 4096)
                if data:
                    self._feed(data)
        finally:
            port.close()


def _host_port(url: str, scheme: str) -> tuple[str, int]:
    rest = url.split("://", 1)[1] if "://" in url else url
    rest = rest.split("/", 1)[0]
    host, _, port = rest.rpartition(":")
    if not host or not port.isdigit():
        raise ValueError(f"{url}: expected {scheme}://HOST:PORT")
    return host.strip("[]"), int(port)


class Wits0Server:
    """A WITS0 TCP server (the emulator's EDR): every connected client gets every frame."""

    def __init__(self, mapping: RigMapping, host: str = "127.0.0.1", port: int = 0):
        self.codec = Wits0Codec(mapping)
        self.host, self.port = host, port
        self.writers: set[asyncio.StreamWriter] = set()
        self.server: asyncio.Server | None = None

    async def start(self) -> None:
        self.server = await asyncio.start_server(self._client, self.host, self.port)
        self.port = self.server.sockets[0].getsockname()[1]

    @property
    def url(self) -> str:
        return f"wits0://{self.host}:{self.port}"

    async def _client(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        self.writers.add(writer)
        try:
            while await reader.read(1024):  # an EDR ignores what clients send
                pass
        except (ConnectionError, OSError):
            pass
        finally:
            self.writers.discard(writer)

    async def publish(self, utc_s: float, values: dict[str, float]) -> None:
        data = b"".join(self.codec.encode(utc_s, values))
        for w in list(self.writers):
            try:
                w.write(data)
            except (ConnectionError, OSError, RuntimeError):
                self.writers.discard(w)

    async def read_command(self, k_hm: float) -> None:
        """WITS0 carries no commands."""
        return None

    async def disconnect(self) -> None:
        for w in list(self.writers):
            w.close()
        self.writers.clear()

    async def stop(self) -> None:
        await self.disconnect()
        if self.server is not None:
            self.server.close()
            with contextlib.suppress(Exception):
                await self.server.wait_closed()
