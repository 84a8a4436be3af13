"""``ftnav run --live``: the Foxglove SDK server seen by a small Python WebSocket client and by
Foxglove's own ``@foxglove/ws-protocol`` client (node), and the ``--mcap`` file read by
``@mcap/core`` (node). Only loopback traffic; every wait is a wait for a condition with a
generous deadline."""

from __future__ import annotations

import base64
import json
import os
import shutil
import signal
import socket
import struct
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytest.importorskip("foxglove")
_dyn = pytest.importorskip("mcap_ros2._dynamic")

from ftnav.scenario import load_scenario  # noqa: E402
from ftnav.sim.log import RunLog  # noqa: E402
from ftnav.sim.loop import run  # noqa: E402

SRC = str(Path(__file__).resolve().parents[2] / "src")
SUBPROTOCOL = "foxglove.sdk.v1"  # the SDK's name for the protocol ws-protocol calls foxglove.websocket.v1
DEADLINE_S = 45.0


# -- a small WebSocket client (RFC 6455, client side, no extensions) ------------------------------
class WsClient:
    def __init__(self, port: int, subprotocol: str = SUBPROTOCOL, timeout_s: float = DEADLINE_S) -> None:
        self.sock = socket.create_connection(("127.0.0.1", port), timeout=timeout_s)
        key = base64.b64encode(os.urandom(16)).decode()
        self.sock.sendall(
            (f"GET / HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
             f"Sec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\nSec-WebSocket-Protocol: {subprotocol}\r\n\r\n"
             ).encode()
        )
        self.buf = b""
        while b"\r\n\r\n" not in self.buf:
            chunk = self.sock.recv(4096)
            if not chunk:
                raise ConnectionError("closed during the handshake")
            self.buf += chunk
        head, self.buf = self.buf.split(b"\r\n\r\n", 1)
        self.status = head.split(b"\r\n")[0].decode()
        self.headers = {
            k.strip().lower(): v.strip() for k, _, v in (ln.decode().partition(":") for ln in head.split(b"\r\n")[1:])
        }

    def _read(self, n: int) -> bytes:
        while len(self.buf) < n:
            chunk = self.sock.recv(1 << 16)
            if not chunk:
                raise ConnectionError("closed")
            self.buf += chunk
        out, self.buf = self.buf[:n], self.buf[n:]
        return out

    def recv(self) -> tuple[int, bytes]:
        """One whole message: (opcode 1 text / 2 binary, payload); pings answered, fragments joined."""
        payload, op0 = b"", None
        while True:
            b0, b1 = self._read(2)
            op, n = b0 & 0x0F, b1 & 0x7F
            if n == 126:
                n = struct.unpack(">H", self._read(2))[0]
            elif n == 127:
                n = struct.unpack(">Q", self._read(8))[0]
            data = self._read(n)
            if op == 9:
                self._send(10, data)
                continue
            if op == 8:
                raise ConnectionError("server closed")
            if op in (1, 2):
                op0 = op
            payload += data
            if b0 & 0x80:
                return int(op0 or 0), payload

    def _send(self, op: int, data: bytes) -> None:
        mask = os.urandom(4)
        n = len(data)
        head = bytes([0x80 | op])
        head += bytes([0x80 | n]) if n < 126 else (bytes([0x80 | 126]) + struct.pack(">H", n) if n < 1 << 16
                                                   else bytes([0x80 | 127]) + struct.pack(">Q", n))
        self.sock.sendall(head + mask + bytes(b ^ mask[i % 4] for i, b in enumerate(data)))

    def send_json(self, obj: dict[str, Any]) -> None:
        self._send(1, json.dumps(obj).encode())

    def close(self) -> None:
        try:
            self._send(8, struct.pack(">H", 1000))
        except OSError:
            pass
        self.sock.close()


class FoxgloveSession:
    """Protocol state over :class:`WsClient`: server info, advertised channels with their
    decoders (built from the advertised ros2msg schemas), subscriptions, decoded messages."""

    def __init__(self, port: int) -> None:
        self.ws = WsClient(port)
        self.info: dict[str, Any] = {}
        self.channels: dict[int, dict[str, Any]] = {}
        self.decoders: dict[int, Any] = {}
        self.subs: dict[int, int] = {}  # subscription id -> channel id
        self.msgs: dict[str, list[tuple[int, Any]]] = {}
        self.times: list[int] = []
        self.states: list[dict[str, Any]] = []
        self.n_sub = 0
        self.retries = 0

    def pump(self, until: Any, timeout_s: float = DEADLINE_S) -> None:
        end = time.monotonic() + timeout_s
        while not until():
            if time.monotonic() > end:
                raise TimeoutError("condition not met in time")
            op, data = self.ws.recv()
            if op == 1:
                self._control(json.loads(data))
            elif op == 2:
                self._binary(data)

    def _control(self, m: dict[str, Any]) -> None:
        if m["op"] == "serverInfo":
            self.info = m
        elif m["op"] == "advertise":
            new = []
            for ch in m["channels"]:
                assert ch["encoding"] == "cdr" and ch["schemaEncoding"] == "ros2msg", ch
                self.channels[ch["id"]] = ch
                self.decoders[ch["id"]] = _dyn.generate_dynamic(ch["schemaName"], ch["schema"])[ch["schemaName"]]
                new.append(ch["id"])
            subs = []
            for cid in new:
                self.n_sub += 1
                self.subs[self.n_sub] = cid
                subs.append({"id": self.n_sub, "channelId": cid})
            self.ws.send_json({"op": "subscribe", "subscriptions": subs})
        elif m["op"] == "playbackState":
            self.states.append(m)
        elif m["op"] == "status" and m["message"].startswith("Unknown channel ID: ") and self.retries < 50:
            # the SDK can answer a subscription that races a channel's creation this way; ask again
            cid = int(m["message"].rsplit(" ", 1)[1])
            self.retries += 1
            self.n_sub += 1
            self.subs[self.n_sub] = cid
            self.ws.send_json({"op": "subscribe", "subscriptions": [{"id": self.n_sub, "channelId": cid}]})

    def _binary(self, data: bytes) -> None:
        if data[0] == 0x01:  # message data: sub id u32, log time u64, payload
            sub, t_ns = struct.unpack_from("<IQ", data, 1)
            ch = self.channels[self.subs[sub]]
            self.msgs.setdefault(ch["topic"], []).append((t_ns, self.decoders[ch["id"]](data[13:])))
        elif data[0] == 0x02:  # time
            self.times.append(struct.unpack_from("<Q", data, 1)[0])
        elif data[0] == 0x05:  # playback state: status u8, time u64, speed f32, did_seek u8, request id
            status = data[1]
            cur, speed, _, n = struct.unpack_from("<QfBI", data, 2)
            rid = data[19 : 19 + n].decode()
            self.states.append({"status": status, "currentTime": cur, "playbackSpeed": speed, "requestId": rid})

    def playback(self, pause: bool, request_id: str, speed: float = 1.0) -> None:
        """Client binary op 0x03: command u8 (0 play, 1 pause), speed f32, had_seek u8, seek u64,
        request id (u32 length + UTF-8)."""
        rid = request_id.encode()
        self.ws._send(2, struct.pack("<BBfBQI", 0x03, int(pause), speed, 0, 0, len(rid)) + rid)


# -- helpers ---------------------------------------------------------------------------------------
def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def start_live(tmp: Path, *args: str) -> tuple[subprocess.Popen[str], int]:
    port = free_port()
    env = {**os.environ, "PYTHONPATH": SRC}
    proc = subprocess.Popen(
        # the clients below leave when they read "Ended", and the server lingers until then; with
        # a backlog longer than any run here, a client that fell behind on a loaded machine
        # (--rate 0) still gets every message
        [sys.executable, "-m", "ftnav.cli", *args, "--live", "--port", str(port), "--linger", "120",
         "--backlog", "1000000", "--no-progress", "--out", str(tmp)],
        env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )
    line = proc.stdout.readline() if proc.stdout else ""  # printed once the server listens
    if not line.startswith("live: ws://127.0.0.1:"):
        proc.kill()
        raise AssertionError(f"no live line: {line!r} {proc.stderr.read() if proc.stderr else ''}")
    return proc, port


def short_fault_scenario(tmp: Path) -> str:
    """``thesis_static_fault`` with the fault at 25 s and a 30 s limit (same room, robot and
    pipeline; the mapping turn and the planning happen before the onset), for the node checks."""
    from importlib import resources

    text = resources.files("ftnav").joinpath("scenarios/thesis_static_fault.yaml").read_text()
    assert "time_limit_s: 400" in text and "onset_s: 60.0" in text
    path = tmp / "short_fault.yaml"
    path.write_text(text.replace("time_limit_s: 400", "time_limit_s: 30").replace("onset_s: 60.0", "onset_s: 25.0"))
    return str(path)


def finish(proc: subprocess.Popen[str]) -> str:
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 0, err
    return out


# -- the run is the same with the hook ------------------------------------------------------------
def test_on_step_hook_leaves_the_run_bit_identical() -> None:
    sc = load_scenario("thesis_static_fault").with_overrides(time_limit_s=4.0)
    seen: list[Any] = []
    a = run(sc, seed=1)
    b = run(sc, seed=1, on_step=lambda r: seen.append((r.k, r.obs.t_s, r.pose_true.copy(), r.final)))
    assert a.outcome == b.outcome and a.log.metadata == b.log.metadata
    assert a.log.arrays.keys() == b.log.arrays.keys()
    for k, v in a.log.arrays.items():
        np.testing.assert_array_equal(v, b.log.arrays[k], err_msg=k)
    assert [s[0] for s in seen] == list(range(a.log.n_steps))  # one call per logged row, in order
    np.testing.assert_array_equal(np.array([s[2] for s in seen]), a.log["pose_true"])
    assert seen[-1][3] and not any(s[3] for s in seen[:-1])


def test_on_step_true_stops_the_run() -> None:
    sc = load_scenario("default")
    res = run(sc, seed=0, on_step=lambda r: r.k >= 5)
    assert res.outcome == "stopped" and res.log.n_steps == 7  # rows 0..5 plus the end row


# -- the live server ---------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def live_fault(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    """``ftnav run thesis_static_fault --live --rate 0`` watched to its end by the Python client,
    pausing and resuming once through the protocol."""
    tmp = tmp_path_factory.mktemp("live")
    proc, port = start_live(tmp, "run", "thesis_static_fault", "--rate", "0")
    s = FoxgloveSession(port)
    try:
        assert s.ws.status.startswith("HTTP/1.1 101") and s.ws.headers["sec-websocket-protocol"] == SUBPROTOCOL
        s.pump(lambda: "/ground_truth" in s.msgs and len(s.msgs["/ground_truth"]) >= 20)
        s.playback(True, "p1")
        s.pump(lambda: any(st["requestId"] == "p1" for st in s.states))

        def read_for(seconds: float, quiet_s: float | None = None) -> None:
            # read what arrives for `seconds`, or until nothing came for `quiet_s`
            end = time.monotonic() + seconds
            while time.monotonic() < end:
                wait = end - time.monotonic() if quiet_s is None else min(quiet_s, end - time.monotonic())
                s.ws.sock.settimeout(max(0.05, wait))
                try:
                    op, data = s.ws.recv()
                except TimeoutError:
                    if quiet_s is not None:
                        break
                    continue
                (s._control(json.loads(data)) if op == 1 else s._binary(data))
            s.ws.sock.settimeout(DEADLINE_S)

        # messages the server queued before it paused may still be on their way (on a loaded
        # machine, several steps' worth): drain until the socket has been quiet for 0.5 s
        read_for(30.0, quiet_s=0.5)
        n_at_pause = len(s.msgs["/ground_truth"])
        read_for(1.5)  # a paused simulation publishes nothing more
        n_paused = len(s.msgs["/ground_truth"])
        s.playback(False, "p2")
        s.pump(lambda: len(s.msgs["/ground_truth"]) > n_paused + 5)
        # to the end: the server says "Ended" and lingers until this client has left
        s.pump(lambda: any(st["status"] == 3 for st in s.states), timeout_s=240)
    finally:
        s.ws.close()
    finish(proc)
    return {"session": s, "log": RunLog.load(tmp / "log.npz"), "n_at_pause": n_at_pause, "n_paused": n_paused}


def test_server_info_and_advertised_schemas(live_fault: dict[str, Any]) -> None:
    s = live_fault["session"]
    assert set(s.info["capabilities"]) >= {"time", "playbackControl"}
    types = {ch["topic"]: ch["schemaName"] for ch in s.channels.values()}
    assert types["/scene"] == "foxglove_msgs/msg/SceneUpdate"
    assert types["/grid/costmap"] == types["/grid/map"] == "foxglove_msgs/msg/Grid"
    assert types["/ground_truth"] == "geometry_msgs/msg/PoseStamped" and types["/tf"] == "tf2_msgs/msg/TFMessage"
    assert types["/ftnav/diag/alarm"] == "std_msgs/msg/Float64"
    assert types["/ftnav/diag/residual"] == "std_msgs/msg/Float64MultiArray"
    assert types["/plan"] == "nav_msgs/msg/Path"


def test_live_messages_match_the_run_log(live_fault: dict[str, Any]) -> None:
    s, log = live_fault["session"], live_fault["log"]
    t_ns = np.round(np.asarray(log["t_s"]) * 1e9).astype(np.int64)
    gt = {t: m for t, m in s.msgs["/ground_truth"]}
    assert len(gt) == log.n_steps  # the client subscribed before the first step: every row arrived
    for k in (0, log.n_steps // 2, log.n_steps - 1):
        m = gt[int(t_ns[k])]
        assert (m.pose.position.x, m.pose.position.y) == tuple(log["pose_true"][k, :2])
        assert m.header.stamp.sec * 10**9 + m.header.stamp.nanosec == t_ns[k]
    # the diagnoser's alarm: off before the fault onset, on from the logged detection
    alarm = {t: m.data for t, m in s.msgs["/ftnav/diag/alarm"]}
    logged = np.asarray(log["tel/diag/alarm"], dtype=float)
    onset_s = log.metadata["faults"][0]["onset_s"]
    first_live = min(t for t, a in alarm.items() if a == 1.0)
    first_log = int(t_ns[np.argmax(logged == 1.0)])
    assert first_live == first_log and first_log > onset_s * 1e9
    assert all(a == 0.0 for t, a in alarm.items() if t < onset_s * 1e9)
    res = {t: np.array(m.data) for t, m in s.msgs["/ftnav/diag/residual"]}
    k = int(np.argmax(logged == 1.0))
    np.testing.assert_array_equal(res[int(t_ns[k])], log["tel/diag/residual"][k])
    # scene: the robot footprint at the true pose, the world once; the robot's map as a Grid
    robot = [e for t, m in s.msgs["/scene"] for e in m.entities if e.id == "robot"]
    assert robot and robot[-1].cylinders[0].pose.position.x == log["pose_true"][-1, 0]
    assert any(e.id == "world" for _, m in s.msgs["/scene"] for e in m.entities)
    g = s.msgs["/grid/costmap"][-1][1]
    cells = np.frombuffer(bytes(g.data), dtype=np.uint8)
    assert cells.size % g.column_count == 0 and 100 in cells and 0 in cells and cells.max() == 100
    assert s.times and s.times == sorted(s.times)


def test_playback_pause_and_resume(live_fault: dict[str, Any]) -> None:
    s = live_fault["session"]
    assert live_fault["n_paused"] <= live_fault["n_at_pause"] + 1  # paused: at most the step in flight
    answers = {st["requestId"]: st["status"] for st in s.states}
    assert answers["p1"] == 1 and answers["p2"] == 0  # Paused, then Playing
    assert any(st["status"] == 3 for st in s.states)  # Ended when the run finished
    assert len(s.msgs["/ground_truth"]) == live_fault["log"].n_steps  # resumed and ran to the end


def test_scan_ranges_match_the_log(tmp_path: Path) -> None:
    proc, port = start_live(tmp_path, "run", "default", "--rate", "0")
    s = FoxgloveSession(port)
    try:
        s.pump(lambda: any(st["status"] == 3 for st in s.states), timeout_s=120)  # to "Ended"
    finally:
        s.ws.close()
    finish(proc)
    log = RunLog.load(tmp_path / "log.npz")
    scans = s.msgs["/scan"]
    assert len(scans) == log.n_steps
    rmax = log.metadata["laser"]["range_max_m"]
    for k in (0, log.n_steps - 1):
        want = np.where(log["laser_ranges_m"][k] >= rmax, np.inf, log["laser_ranges_m"][k]).astype(np.float32)
        np.testing.assert_array_equal(np.asarray(scans[k][1].ranges, dtype=np.float32), want)


def test_sigint_ends_cleanly_and_writes_outputs(tmp_path: Path) -> None:
    proc, port = start_live(tmp_path, "run", "default", "--rate", "1")
    s = FoxgloveSession(port)
    try:
        s.pump(lambda: len(s.msgs.get("/ground_truth", [])) >= 3)
        proc.send_signal(signal.SIGINT)
        out = finish(proc)
    finally:
        s.ws.close()
    assert "stopped" in out
    log = RunLog.load(tmp_path / "log.npz")
    assert log.metadata["outcome"] == "stopped" and (tmp_path / "metrics.json").exists()


def test_port_in_use_is_a_one_line_error(tmp_path: Path) -> None:
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        r = subprocess.run([sys.executable, "-m", "ftnav.cli", "run", "default", "--live", "--port", str(port)],
                           env={**os.environ, "PYTHONPATH": SRC}, capture_output=True, text=True, timeout=120)
    assert r.returncode == 2
    assert r.stderr.count("\n") == 1 and r.stderr.startswith("ftnav: error: --live: cannot serve on 127.0.0.1:")


def test_bad_backlog_is_a_one_line_error(capsys: pytest.CaptureFixture[str]) -> None:
    from ftnav.cli import main

    assert main(["run", "default", "--live", "--port", "0", "--backlog", "3"]) == 2
    assert capsys.readouterr().err == "ftnav: error: --backlog: 3: must be an integer in [16, 10000000]\n"


def test_close_without_a_client_does_not_linger() -> None:
    from ftnav.io.live import LiveStream

    stream = LiveStream(port=0, handle_sigint=False)
    t0 = time.monotonic()
    stream.close(linger_s=30.0)
    assert time.monotonic() - t0 < 10.0  # no client subscribed: stops at once, not after 30 s


def test_missing_extra_is_a_one_line_error(monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    from ftnav.cli import main

    monkeypatch.setitem(sys.modules, "foxglove", None)  # import foxglove -> ImportError
    assert main(["run", "default", "--live"]) == 2
    err = capsys.readouterr().err
    assert err == "ftnav: error: --live needs the optional dependency foxglove-sdk: pip install ftnav[live]\n"


def test_layout_command_writes_the_shipped_layout(tmp_path: Path) -> None:
    from ftnav.cli import main

    assert main(["layout", "--out", str(tmp_path / "ftnav.json")]) == 0
    lay = json.loads((tmp_path / "ftnav.json").read_text())
    cfg = lay["configById"]
    assert cfg["3D!ftnav"]["followTf"] == "map" and "/scene" in cfg["3D!ftnav"]["topics"]
    paths = {p["value"] for c in cfg.values() for p in c.get("paths", [])}
    assert {"/ftnav/diag/residual.data[0]", "/ftnav/diag/threshold.data[0]", "/ftnav/diag/theta_hat.data[0]",
            "/ftnav/diag/alarm.data", "/cmd_vel.linear.x"} <= paths

    def panels(node: Any) -> list[str]:
        return [node] if isinstance(node, str) else panels(node["first"]) + panels(node["second"])

    assert sorted(panels(lay["layout"])) == sorted(cfg)


# -- node: Foxglove's own protocol client and MCAP reader ---------------------------------------------
@pytest.fixture(scope="module")
def node_modules(tmp_path_factory: pytest.TempPathFactory) -> Path:
    node, npm = shutil.which("node"), shutil.which("npm")
    if not node or not npm:
        pytest.skip("node / npm not on PATH: the @foxglove/ws-protocol and @mcap/core checks need them")
    cache = Path(os.environ.get("FTNAV_NODE_CACHE", Path.home() / ".cache" / "ftnav-node"))
    mods = cache / "node_modules"
    pkgs = ["@foxglove/ws-protocol@0.8.0", "@mcap/core@2.2.2", "ws@8", "@foxglove/rosmsg@5",
            "@foxglove/rosmsg2-serialization@3", "fzstd@0.1"]
    marker = cache / ("installed-" + "-".join(p.replace("/", "_") for p in pkgs))
    if not marker.exists():
        cache.mkdir(parents=True, exist_ok=True)
        r = subprocess.run([npm, "install", "--no-audit", "--no-fund", "--prefix", str(cache), *pkgs],
                           capture_output=True, text=True, timeout=300)
        if r.returncode != 0:
            pytest.skip(f"npm install failed (offline?): {r.stderr.strip().splitlines()[-1:]}")
        marker.write_text("ok\n")
    return mods


NODE_WS = r"""
const { FoxgloveClient } = require("@foxglove/ws-protocol");
const WebSocket = require("ws");
const { parse } = require("@foxglove/rosmsg");
const { MessageReader } = require("@foxglove/rosmsg2-serialization");
// The SDK speaks this protocol under the name foxglove.sdk.v1 (ws-protocol >= 0.7.5 leaves the
// subprotocol check to the handshake). ws-protocol 0.8.0 has no playback-control messages, so the
// pause / play requests (client binary op 0x03) and the playback states (server op 0x05) go
// through the same socket directly.
const ws = new WebSocket(process.argv[2], ["foxglove.sdk.v1"]);
const client = new FoxgloveClient({ ws });
const subs = new Map(), readers = new Map(), byId = new Map();
const out = { protocol: null, capabilities: null, topics: {}, truth: [], alarm: [], states: [], times: 0, errors: [] };
function request(pause, id) {
  const rid = Buffer.from(id);
  const b = Buffer.alloc(19 + rid.length);
  b.writeUInt8(0x03, 0); b.writeUInt8(pause ? 1 : 0, 1); b.writeFloatLE(1.0, 2); b.writeUInt8(0, 6);
  b.writeBigUInt64LE(0n, 7); b.writeUInt32LE(rid.length, 15); rid.copy(b, 19);
  ws.send(b);
}
ws.on("open", () => { out.protocol = ws.protocol; });
ws.on("message", (data, isBinary) => {
  const b = new Uint8Array(data instanceof ArrayBuffer ? data : data.buffer);
  if (isBinary && b[0] === 0x05) {
    out.states.push(b[1]);
    if (b[1] === 3) ws.close();  // "Ended": every message of the run came before it
  }
});
client.on("serverInfo", (i) => { out.capabilities = i.capabilities; });
function sub(c) { subs.set(client.subscribe(c.id), c); }
client.on("advertise", (cs) => {
  for (const c of cs) {
    byId.set(c.id, c);
    readers.set(c.id, new MessageReader(parse(c.schema, { ros2: true })));
    out.topics[c.topic] = c.schemaName;
    sub(c);
  }
});
client.on("status", (s) => {  // a subscription that raced the channel's creation: ask again
  const m = /^Unknown channel ID: (\d+)/.exec(s.message);
  if (m && byId.has(Number(m[1]))) sub(byId.get(Number(m[1])));
});
client.on("time", () => { out.times += 1; });
let paused = false;
client.on("message", ({ subscriptionId, timestamp, data }) => {
  const c = subs.get(subscriptionId);
  const m = readers.get(c.id).readMessage(new Uint8Array(data.buffer, data.byteOffset, data.byteLength));
  if (c.topic === "/ground_truth") out.truth.push([String(timestamp), m.pose.position.x, m.pose.position.y]);
  if (c.topic === "/ftnav/diag/alarm") out.alarm.push([String(timestamp), m.data]);
  if (c.topic === "/ground_truth" && out.truth.length === 10 && !paused) {
    paused = true;
    request(true, "n1");
    setTimeout(() => request(false, "n2"), 500);
  }
});
client.on("close", () => { console.log(JSON.stringify(out)); process.exit(0); });
client.on("error", (e) => {  // ws-protocol 0.8.0 cannot parse op 0x05 (playback state): read above
  const t = String((e && e.message) || e);
  if (!t.includes("opcode in binary message: 5")) out.errors.push(t);
});
setTimeout(() => { console.log(JSON.stringify(out)); process.exit(3); }, 150000);  // a deadline only
"""

NODE_MCAP = r"""
const { McapIndexedReader } = require("@mcap/core");
const fzstd = require("fzstd");
const fs = require("fs");
const { parse } = require("@foxglove/rosmsg");
const { MessageReader } = require("@foxglove/rosmsg2-serialization");
(async () => {
  const buf = fs.readFileSync(process.argv[2]);
  const readable = { size: async () => BigInt(buf.length),
    read: async (off, len) => new Uint8Array(buf.buffer, buf.byteOffset + Number(off), Number(len)) };
  const decompressHandlers = { zstd: (data, size) => fzstd.decompress(data, new Uint8Array(Number(size))) };
  const r = await McapIndexedReader.Initialize({ readable, decompressHandlers });
  const readers = new Map(), topics = {};
  for (const [id, ch] of r.channelsById) {
    const sc = r.schemasById.get(ch.schemaId);
    topics[ch.topic] = { schema: sc.name, encoding: ch.messageEncoding, count: 0 };
    readers.set(id, new MessageReader(parse(new TextDecoder().decode(sc.data), { ros2: true })));
  }
  const truth = [], entities = new Set();
  for await (const m of r.readMessages()) {
    const ch = r.channelsById.get(m.channelId);
    topics[ch.topic].count += 1;
    const msg = readers.get(m.channelId).readMessage(m.data);
    if (ch.topic === "/ground_truth") truth.push([String(m.logTime), msg.pose.position.x, msg.pose.position.y]);
    if (ch.topic === "/scene") for (const e of msg.entities) entities.add(e.id.split("/")[0]);
  }
  console.log(JSON.stringify({ profile: r.header.profile, topics, truth, entities: [...entities] }));
})().catch((e) => { console.error(String(e)); process.exit(1); });
"""


def _node(mods: Path, script: str, *args: str, timeout_s: float = 180) -> dict[str, Any]:
    path = mods.parent / f"ftnav_check_{abs(hash(script))}.js"
    path.write_text(script)
    r = subprocess.run(["node", str(path), *args], env={**os.environ, "NODE_PATH": str(mods)},
                       capture_output=True, text=True, timeout=timeout_s)
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout.strip().splitlines()[-1])


def test_foxglove_ws_protocol_client(node_modules: Path, tmp_path: Path) -> None:
    proc, port = start_live(tmp_path, "run", short_fault_scenario(tmp_path), "--rate", "0")
    try:
        got = _node(node_modules, NODE_WS, f"ws://127.0.0.1:{port}")
    except BaseException:
        proc.kill()
        proc.communicate()
        raise
    finish(proc)
    log = RunLog.load(tmp_path / "log.npz")
    assert got["protocol"] == SUBPROTOCOL and not got["errors"]
    assert set(got["capabilities"]) >= {"time", "playbackControl"}
    assert got["topics"]["/scene"] == "foxglove_msgs/msg/SceneUpdate" and got["times"] >= log.n_steps
    t_ns = np.round(np.asarray(log["t_s"]) * 1e9).astype(np.int64)
    truth = {int(t): (x, y) for t, x, y in got["truth"]}
    assert len(truth) == log.n_steps
    for k in (0, log.n_steps - 1):
        assert truth[int(t_ns[k])] == tuple(log["pose_true"][k, :2])
    first_alarm = min(int(t) for t, a in got["alarm"] if a == 1.0)
    assert first_alarm == int(t_ns[np.argmax(np.asarray(log["tel/diag/alarm"], dtype=float) == 1.0)])
    # paused, then playing again, then "Ended" (the server lingers until this client has left)
    states = got["states"]
    assert 1 in states and 0 in states[states.index(1):] and states[-1] == 3, states


def test_mcap_read_by_mcap_core(node_modules: Path, tmp_path: Path) -> None:
    mcap = tmp_path / "run.mcap"
    r = subprocess.run([sys.executable, "-m", "ftnav.cli", "run", short_fault_scenario(tmp_path), "--mcap", str(mcap),
                        "--out", str(tmp_path), "--no-progress"], env={**os.environ, "PYTHONPATH": SRC},
                       capture_output=True, text=True, timeout=180)
    assert r.returncode == 0, r.stderr
    got = _node(node_modules, NODE_MCAP, str(mcap))
    log = RunLog.load(tmp_path / "log.npz")
    assert got["profile"] == "ros2"
    assert all(v["encoding"] == "cdr" for v in got["topics"].values())
    assert got["topics"]["/scene"]["schema"] == "foxglove_msgs/msg/SceneUpdate"
    assert got["topics"]["/grid/costmap"]["schema"] == "foxglove_msgs/msg/Grid"
    assert got["topics"]["/ground_truth"]["count"] == log.n_steps
    assert {"world", "goal", "robot", "trail"} <= set(got["entities"])
    t_ns = np.round(np.asarray(log["t_s"]) * 1e9).astype(np.int64)
    assert [int(t) for t, _, _ in got["truth"]] == t_ns.tolist()
    np.testing.assert_array_equal(np.array([[x, y] for _, x, y in got["truth"]]), log["pose_true"][:, :2])


def test_batch_streams_each_run_in_this_process(tmp_path: Path) -> None:
    from ftnav.experiments.batch import make_jobs, parse_faults, run_batch
    from ftnav.experiments.suites import suite_worlds

    jobs = make_jobs(suite_worlds("paper", 1), ["goto"], [0, 1], parse_faults(None), None)
    seen: list[tuple[str, int]] = []
    recs = run_batch(jobs, tmp_path, workers=2, progress=False,
                     on_step=lambda r: seen.append((r.scenario.name, r.k)))  # workers ignored with on_step
    assert len(recs) == 2 and all(r["outcome"] != "exception" for r in recs)
    starts = [i for i, (_, k) in enumerate(seen) if k == 0]
    assert len(starts) == 2  # two runs, one after another, each from its row 0
    assert sum(r["steps"] for r in recs) <= len(seen)


@pytest.mark.parametrize("label", ["", "a", "ab", "abc", "residual", "sector_d_m"])
@pytest.mark.parametrize("n", [0, 1, 2, 3, 20])
def test_fast_cdr_equals_the_reference_encoder(label: str, n: int) -> None:
    from ftnav.io.live import fast_cdr
    from ftnav.io.ros2_msgdefs import msgdef_text

    rng = np.random.default_rng(n)
    cases = [("std_msgs/Float64", {"data": float(rng.normal())}),
             ("std_msgs/Float64MultiArray", {"layout": {"dim": [{"label": label, "size": n, "stride": n}],
                                                        "data_offset": 0}, "data": rng.normal(size=n).tolist()})]
    for typ, msg in cases:
        name = typ.replace("/", "/msg/")
        ref = bytes(_dyn.serialize_dynamic(name, msgdef_text(typ))[name](msg))
        assert fast_cdr(typ, msg) == ref, (typ, label, n)


def test_readme_live_commands_parse() -> None:
    import re

    from ftnav.cli import build_parser

    text = (Path(__file__).resolve().parents[2] / "README.md").read_text()
    block = re.search(r"## Watching a run live in Foxglove.*?```\n(.*?)```", text, re.S).group(1)
    lines = [ln.split("#")[0].strip() for ln in block.splitlines()]
    cmds = [ln.split()[1:] for ln in lines if ln.startswith("ftnav ")]
    assert len(cmds) == 5
    for args in cmds:
        ns = build_parser().parse_args(args)
        assert ns.func is not None and (ns.command == "layout" or ns.live)
