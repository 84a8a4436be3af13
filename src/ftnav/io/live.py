"""Watch a run live in Foxglove: a WebSocket server of the official Foxglove SDK (``foxglove-sdk``).

:class:`LiveStream` is an ``on_step`` hook for :func:`ftnav.sim.loop.run`: after each control
step it publishes the step on the same topics, with the same ROS 2 / ``foxglove_msgs`` schemas
(CDR) and the same time stamps as the MCAP file :func:`ftnav.io.mcap_log.write_mcap` writes
(both build their messages with :func:`ftnav.io.mcap_log.step_messages`), so one layout
(:func:`layout_json`, ``ftnav layout``) serves the live view and the replay.

The server advertises the ``time`` capability (the simulation time of every step) and
``playbackControl``: Foxglove's play / pause buttons pause and resume the simulation and its
speed control scales ``rate`` (seeking is not possible in a running simulation and is ignored).
``rate`` paces the loop to wall time (1.0 = real time, 0 = as fast as it can). The first
Ctrl-C (SIGINT) ends the run as ``stopped`` at the next step, so the caller still writes the
run's outputs; the server stops in :meth:`LiveStream.close`.

The simulation never reads anything from the stream: a run with it is the same run as without
it (tested). Messages the run publishes before a client subscribes are not kept, except the
latched topics (world, maps, goal, static transform), which a new subscriber gets again.
"""

from __future__ import annotations

import contextlib
import signal
import struct
import threading
import time
from collections.abc import Iterator
from importlib import resources
from typing import Any

import numpy as np

from ftnav.errors import FtnavError
from ftnav.io import MissingExtraError
from ftnav.io.mcap_log import (
    StepGeometry,
    map_messages,
    plan_message,
    signal_message,
    static_messages,
    step_messages,
)
from ftnav.io.ros2_msgdefs import full_name, msgdef_text
from ftnav.io.scene import costmap_config_for

__all__ = ["LiveError", "LiveStream", "layout_json", "run_meta", "DEFAULT_PORT", "add_live_arguments", "live_from_args",
           "fast_cdr"]

DEFAULT_PORT = 8765
DEFAULT_BACKLOG = 16384  # messages per client (the SDK's default, 1024, is ~20 steps of every topic)
MAX_BACKLOG = 10_000_000
LINGER_S = 2.0  # close(): default wait for the connected viewers to receive the end of the run


class LiveError(FtnavError):
    """The live server could not start (port in use, bad host)."""


def layout_json() -> str:
    """The Foxglove layout shipped with ftnav (``ftnav/data/foxglove_layout.json``).

    >>> import json
    >>> json.loads(layout_json())["configById"]["3D!ftnav"]["followTf"]
    'map'
    """
    return resources.files("ftnav").joinpath("data/foxglove_layout.json").read_text(encoding="utf-8")


def run_meta(scenario: Any) -> dict[str, Any]:
    """The part of a run log's metadata the per-step messages need (laser geometry, robot,
    control period, goal), from the scenario, as :func:`ftnav.sim.loop.run` stores it."""
    m = scenario.model
    laser = scenario.laser
    return {
        "control_dt_s": m.control_dt_s,
        "robot": {"radius_m": scenario.robot.radius_m, "wheel_base_m": scenario.robot.wheel_base_m},
        "goal_xy_m": scenario.goal_xy_m.tolist(),
        "goal_tolerance_m": m.goal_tolerance_m,
        "laser": None
        if laser is None
        else {
            "n_beams": laser.n_beams,
            "range_min_m": laser.range_min_m,
            "range_max_m": laser.range_max_m,
            "mount_x_m": laser.mount_x_m,
            "angles_rad": laser.angles_rad.tolist(),
        },
    }


def _sdk() -> Any:
    try:
        import foxglove
        import foxglove.websocket  # noqa: F401
    except ImportError:
        raise MissingExtraError("--live", "foxglove-sdk", "live") from None
    try:
        from mcap_ros2._dynamic import serialize_dynamic  # noqa: F401
    except ImportError:
        raise MissingExtraError("--live", "mcap-ros2-support", "live") from None
    return foxglove


class LiveStream:
    """A Foxglove WebSocket server fed by ``run(..., on_step=stream)``.

    Parameters
    ----------
    host : str
        Address to bind (default loopback only).
    port : int
        TCP port; 0 picks a free one (see :attr:`port`).
    rate : float
        Pace: simulated seconds per wall second (1.0 real time, 0 as fast as possible).
    backlog : int
        Messages the server buffers per client (the SDK's ``message_backlog_size``). A client
        that falls further behind (likely at ``rate=0``) loses the oldest messages; the default
        holds about 350 steps of every topic.
    start_time_ns : int
        Epoch of ``t_s = 0`` (ns), as for :func:`~ftnav.io.mcap_log.write_mcap` (default 0).
    wait_for_client_s : float or None
        Hold the first step until a client subscribes, at most this long (None: forever,
        0: do not wait).
    handle_sigint : bool
        The first Ctrl-C stops the run at the next step (only from the main thread).
    interrupt : bool
        Stop by raising ``KeyboardInterrupt`` from the hook instead of ending the run as
        ``stopped`` (a batch must not record a stopped run as done).

    Raises
    ------
    LiveError
        When the server cannot bind (``port`` in use).
    MissingExtraError
        Without the ``live`` extra.
    """

    def __init__(
        self,
        host: str = "127.0.0.1",
        port: int = DEFAULT_PORT,
        rate: float = 1.0,
        backlog: int = DEFAULT_BACKLOG,
        start_time_ns: int = 0,
        wait_for_client_s: float | None = 0.0,
        handle_sigint: bool = True,
        name: str = "ftnav",
        interrupt: bool = False,
    ) -> None:
        if not (rate >= 0.0):
            raise LiveError(f"--rate: {rate}: must be >= 0")
        if not (isinstance(backlog, int) and 16 <= backlog <= MAX_BACKLOG):
            raise LiveError(f"--backlog: {backlog}: must be an integer in [16, {MAX_BACKLOG}]")
        fg = _sdk()
        from foxglove.websocket import Capability

        self.rate = float(rate)
        self.interrupt = interrupt
        self.t0_ns = int(start_time_ns)
        self.wait_for_client_s = wait_for_client_s
        self._fg = fg
        self._ctx = fg.Context()
        self._cv = threading.Condition()
        self._paused = False
        self._speed = 1.0
        self._stop = False
        self._subscribed = False
        self._live_subs: set[tuple[int, int]] = set()  # (client id, channel id) now subscribed
        self._resend: set[str] = set()
        self._channels: dict[str, Any] = {}
        self._encoders: dict[str, Any] = {}
        self._latched: dict[str, tuple[str, bytes, int]] = {}
        self._scenario: Any = None
        self._used = False
        self._t_ns = self.t0_ns
        self._anchor: tuple[float, float] | None = None  # (wall s, sim s) the pace counts from
        self.n_steps = 0
        self.n_messages = 0
        try:
            self.server = fg.start_server(
                name=name,
                host=host,
                port=int(port),
                capabilities=[Capability.Time, Capability.PlaybackControl],
                server_listener=_Listener(self),
                context=self._ctx,
                playback_time_range=(self.t0_ns, self.t0_ns + 10**18),
                message_backlog_size=int(backlog),
            )
        except Exception as e:  # the SDK raises a plain RuntimeError on a bind failure
            reason = str(e).splitlines()[0] if str(e) else type(e).__name__
            raise LiveError(f"--live: cannot serve on {host}:{port}: {reason}") from None
        self.host = host
        self._old_sigint: Any = None
        if handle_sigint and threading.current_thread() is threading.main_thread():
            self._old_sigint = signal.signal(signal.SIGINT, self._on_sigint)

    # -- info ------------------------------------------------------------------------------
    @property
    def port(self) -> int:
        return int(self.server.port)

    @property
    def url(self) -> str:
        """``ws://host:port`` to open in Foxglove (Open connection -> Foxglove WebSocket)."""
        return f"ws://{self.host}:{self.port}"

    def app_url(self) -> str:
        """The Foxglove web app link that opens this server."""
        return str(self.server.app_url() or "")

    # -- control (server threads) -------------------------------------------------------------
    def _on_sigint(self, signum: int, frame: Any) -> None:
        self.stop()
        if self._old_sigint is not None:  # a second Ctrl-C interrupts at once
            signal.signal(signal.SIGINT, self._old_sigint)
            self._old_sigint = None

    def stop(self) -> None:
        """End the run at its next step (as ``stopped``)."""
        with self._cv:
            self._stop = True
            self._cv.notify_all()

    def _playback(self, req: Any) -> Any:
        from foxglove.websocket import PlaybackCommand, PlaybackState, PlaybackStatus

        with self._cv:
            if req.playback_speed and req.playback_speed > 0:
                self._speed = float(req.playback_speed)
            self._paused = req.playback_command == PlaybackCommand.Pause
            self._anchor = None
            self._cv.notify_all()
            status = PlaybackStatus.Paused if self._paused else PlaybackStatus.Playing
            return PlaybackState(status, int(self._t_ns), self._speed, False, req.request_id)

    def _client_sub(self, client_id: int, channel_id: int, on: bool) -> None:
        with self._cv:
            (self._live_subs.add if on else self._live_subs.discard)((int(client_id), int(channel_id)))
            self._cv.notify_all()

    def _subscribe(self, topic: str) -> None:
        with self._cv:
            self._subscribed = True
            if topic in self._latched:
                self._resend.add(topic)
            self._cv.notify_all()

    # -- publishing (the simulation's thread) -----------------------------------------------
    def _channel(self, topic: str, typ: str) -> Any:
        ch = self._channels.get(topic)
        if ch is None:
            name = full_name(typ)
            text = msgdef_text(typ)
            if typ not in self._encoders:
                from mcap_ros2._dynamic import serialize_dynamic

                self._encoders[typ] = serialize_dynamic(name, text)[name]
            schema = self._fg.Schema(name=name, encoding="ros2msg", data=text.encode())
            ch = self._channels[topic] = self._fg.Channel(topic, schema=schema, message_encoding="cdr",
                                                          context=self._ctx)
        return ch

    def _publish(self, topic: str, typ: str, msg: dict[str, Any], t_ns: int, latch: bool = False) -> None:
        ch = self._channel(topic, typ)
        data = fast_cdr(typ, msg)
        if data is None:
            data = bytes(self._encoders[typ](msg))
        if latch:  # sent again to each new subscriber
            self._latched[topic] = (typ, data, t_ns)
        ch.log(data, log_time=int(t_ns))
        self.n_messages += 1

    def prepare(self, scenario: Any) -> None:
        """Advertise the run's channels and publish its latched messages (world, maps, goal,
        static transform) before it starts. Channels advertised before a client connects reach
        it in its first advertisement, which is the safest moment (see the README's note on
        subscriptions racing new channels); ``run`` calls this itself on its first step."""
        if self._used:
            self.server.clear_session()  # a new run of a batch: clients reset their state
        self._scenario, self._used = scenario, False
        self._latched.clear()
        meta = run_meta(scenario)
        self._geo = StepGeometry.from_meta(meta, scenario.source, scenario)
        self._cm_cfg: Any = None
        self._last_map_t: float | None = None
        self._n_plans = 0
        self._prev_xy: Any = None
        # the per-step ROS topics exist from the start, so a client can subscribe before step 0
        for topic, typ in (("/scan", "sensor_msgs/LaserScan"), ("/odom", "nav_msgs/Odometry"),
                           ("/tf", "tf2_msgs/TFMessage"), ("/ground_truth", "geometry_msgs/PoseStamped"),
                           ("/pose_estimate", "geometry_msgs/PoseStamped"), ("/cmd_vel", "geometry_msgs/Twist"),
                           ("/plan", "nav_msgs/Path"), ("/ftnav/mode", "std_msgs/String")):
            if topic != "/scan" or self._geo.has_laser:
                self._channel(topic, typ)
        for topic, typ, msg in static_messages(self.t0_ns, meta, scenario):
            self._publish(topic, typ, msg, self.t0_ns, latch=True)
        info = f"scenario {scenario.name} | navigator {scenario.model.navigator.name} | source {scenario.source}"
        self._publish("/ftnav/run", "std_msgs/String", {"data": info}, self.t0_ns, latch=True)

    def _start_run(self, scenario: Any) -> None:
        from foxglove.websocket import PlaybackState, PlaybackStatus

        if scenario is not self._scenario or self._used:
            self.prepare(scenario)
        self._used = True
        playing = PlaybackState(PlaybackStatus.Playing, self.t0_ns, self._speed, False, None)
        self.server.broadcast_playback_state(playing)
        if self.wait_for_client_s != 0:
            wait_s = self.wait_for_client_s
            deadline = None if wait_s is None else time.monotonic() + wait_s
            with self._cv:
                while not (self._subscribed or self._stop):
                    left = None if deadline is None else deadline - time.monotonic()
                    if left is not None and left <= 0:
                        break
                    self._cv.wait(timeout=0.2 if left is None else min(left, 0.2))

    def __call__(self, rec: Any) -> bool:
        """The ``on_step`` hook: publish row ``rec`` (a :class:`~ftnav.sim.loop.RunStep`),
        then pace, pause or stop. Returns True to end the run."""
        if self._stop and self.interrupt:
            raise KeyboardInterrupt
        if rec.k == 0:
            self._start_run(rec.scenario)
        obs = rec.obs
        t_ns = self.t0_ns + int(round(obs.t_s * 1e9))
        self._t_ns = t_ns
        with self._cv:
            resend, self._resend = self._resend, set()
        for topic in resend:
            typ, data, tl = self._latched[topic]
            self._channels[topic].log(data, log_time=tl)
        pose = np.asarray(rec.pose_true, dtype=float)
        ranges = obs.laser.ranges_m if obs.laser is not None else None
        msgs = step_messages(
            rec.k, t_ns, self._geo, pose_true=pose, pose_odom=obs.odom_pose, pose_est=obs.pose, ranges_m=ranges,
            wheel_meas_mps=obs.wheel_speeds_mps,
            cmd=(_finite(rec.cmd.v_mps), _finite(rec.cmd.w_radps)),
            prev_xy_m=self._prev_xy, t_s=float(obs.t_s),
        )
        self._prev_xy = pose[:2].copy()
        for topic, typ, msg in self._maps(rec.navigator):
            self._publish(topic, typ, msg, t_ns, latch=True)
        msgs += self._plans(rec.navigator)
        signals: list[tuple[str, Any]] = [("mode", rec.cmd.mode),
                                          ("wheel_meas_mps", obs.wheel_speeds_mps)]
        if obs.depth is not None:
            signals.append(("depth_m", obs.depth.depth_m))
        signals += [("tel/nav/" + k, v) for k, v in rec.nav_telemetry.items()]
        signals += [("tel/diag/" + k, v) for k, v in rec.diag_telemetry.items()]
        for key, value in signals:
            sig = signal_message(key, _plain(value))
            if sig is not None:
                msgs.append(sig)
        for topic, typ, msg in msgs:
            self._publish(topic, typ, msg, t_ns)
        self.server.broadcast_time(t_ns)
        self.n_steps += 1
        stop = self._pace(float(obs.t_s))
        if stop and self.interrupt:
            raise KeyboardInterrupt
        return stop

    def _maps(self, navigator: Any) -> list[tuple[str, str, dict[str, Any]]]:
        out: list[tuple[str, str, dict[str, Any]]] = []
        if hasattr(navigator, "map_history"):
            hist = navigator.map_history()
            if hist and hist[-1][0] != self._last_map_t:
                tm, g = hist[-1]
                self._last_map_t = tm
                if self._cm_cfg is None:
                    self._cm_cfg = costmap_config_for(self._scenario, navigator)
                out += map_messages(self.t0_ns + int(round(tm * 1e9)), g.data, g.resolution_m,
                                    tuple(g.origin_xy_m), self._cm_cfg)
        return out

    def _plans(self, navigator: Any) -> list[tuple[str, str, dict[str, Any]]]:
        out: list[tuple[str, str, dict[str, Any]]] = []
        if hasattr(navigator, "plan_history"):
            plans = navigator.plan_history()
            for tp, path in plans[self._n_plans:]:
                out.append(plan_message(self.t0_ns + int(round(tp * 1e9)), path))
            self._n_plans = len(plans)
        return out

    def _pace(self, t_s: float) -> bool:
        with self._cv:
            while self._paused and not self._stop:
                self._cv.wait(timeout=0.5)
            if self._stop:
                return True
            if self.rate <= 0:
                return False
            now = time.monotonic()
            if self._anchor is None:
                self._anchor = (now, t_s)
            wall = self._anchor[0] + (t_s - self._anchor[1]) / (self.rate * self._speed)
            while not self._stop and not self._paused and self._anchor is not None:
                left = wall - time.monotonic()
                if left <= 0:
                    break
                self._cv.wait(timeout=left)
            if self._paused:  # paused while waiting: hold here, then pace from the resume
                while self._paused and not self._stop:
                    self._cv.wait(timeout=0.5)
            return self._stop

    def close(self, linger_s: float = LINGER_S) -> None:
        """Tell clients the run ended, stop the server, restore the SIGINT handler.

        The SDK sends from its own threads and drops what is still queued when the server stops:
        a viewer that fell behind (``rate=0``) would lose the last steps and the "Ended" state.
        So with a client subscribed, close() keeps serving until every client has left,
        ``linger_s`` has passed or Ctrl-C; with no client it stops at once."""
        from foxglove.websocket import PlaybackState, PlaybackStatus

        try:
            self.server.broadcast_playback_state(PlaybackState(PlaybackStatus.Ended, self._t_ns, self._speed, False,
                                                               None))
            end = time.monotonic() + max(0.0, linger_s)
            with self._cv:
                while self._live_subs and not self._stop and (left := end - time.monotonic()) > 0:
                    self._cv.wait(timeout=left)
        finally:
            if self._old_sigint is not None:
                signal.signal(signal.SIGINT, self._old_sigint)
                self._old_sigint = None
            self.server.stop()

    def __enter__(self) -> LiveStream:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


class _Listener:
    """The SDK's ``ServerListener``: subscriptions and playback requests, on server threads."""

    def __init__(self, stream: LiveStream) -> None:
        self.stream = stream

    def on_subscribe(self, client: Any, channel: Any) -> None:
        self.stream._client_sub(client.id, channel.id, True)
        self.stream._subscribe(channel.topic)

    def on_unsubscribe(self, client: Any, channel: Any) -> None:
        self.stream._client_sub(client.id, channel.id, False)

    def on_playback_control_request(self, request: Any) -> Any:
        return self.stream._playback(request)


_CDR_LE = b"\x00\x01\x00\x00"  # CDR encapsulation header: little-endian, no options


def fast_cdr(typ: str, msg: dict[str, Any]) -> bytes | None:
    """CDR bytes of the two most frequent live messages, ``std_msgs/Float64`` and a one-dimension
    ``std_msgs/Float64MultiArray``, written with ``struct`` / numpy instead of the generic
    encoder of ``mcap-ros2-support`` (the reference; a test compares the bytes); None for other
    messages.

    >>> fast_cdr("std_msgs/Float64", {"data": 1.0}).hex()
    '00010000000000000000f03f'
    """
    if typ == "std_msgs/Float64":
        return _CDR_LE + struct.pack("<d", float(msg["data"]))
    if typ == "std_msgs/Float64MultiArray" and len(msg["layout"]["dim"]) == 1:
        d = msg["layout"]["dim"][0]
        label = str(d["label"]).encode() + b"\x00"
        body = bytearray(struct.pack("<II", 1, len(label)) + label)
        body += b"\x00" * (-len(body) % 4)  # uint32 fields align to 4 (offsets after the header)
        body += struct.pack("<III", int(d["size"]), int(d["stride"]), int(msg["layout"]["data_offset"]))
        data = np.asarray(msg["data"], dtype="<f8")
        body += struct.pack("<I", data.size)
        if data.size:
            body += b"\x00" * (-len(body) % 8)  # float64 aligns to 8
            body += data.tobytes()
        return _CDR_LE + bytes(body)
    return None


def _finite(v: float) -> float:
    return float(v) if np.isfinite(v) else 0.0


def _plain(v: Any) -> Any:
    """A telemetry value as the run log stores it (bools and ints as float, arrays as float)."""
    if isinstance(v, (bool, np.bool_, int, np.integer)) and not isinstance(v, str):
        return float(v)
    if isinstance(v, np.ndarray) and v.dtype.kind in "biu":
        return v.astype(float)
    return v


def add_live_arguments(p: Any) -> None:
    """``--live``, ``--host``, ``--port``, ``--rate``, ``--backlog``, ``--linger`` on an argparse (sub)parser."""
    p.add_argument("--live", action="store_true", help="stream the run to Foxglove (WebSocket; extra `live`)")
    p.add_argument("--host", default="127.0.0.1", help="--live: address to bind (default: loopback only)")
    p.add_argument("--port", type=int, default=DEFAULT_PORT, help=f"--live: port (default {DEFAULT_PORT}; 0 = any)")
    p.add_argument("--rate", type=float, default=1.0, help="--live: sim seconds per wall second (0 = no pacing)")
    p.add_argument("--backlog", type=int, default=DEFAULT_BACKLOG, metavar="N",
                   help="--live: messages buffered per viewer; one that falls further behind loses the oldest "
                        f"(default {DEFAULT_BACKLOG}, about 350 steps of every topic)")
    p.add_argument("--linger", type=float, default=LINGER_S, metavar="SECONDS",
                   help="--live: after the run, keep serving until every viewer has disconnected or SECONDS "
                        f"have passed, so a viewer that fell behind still gets the last steps (default {LINGER_S:g})")


@contextlib.contextmanager
def live_from_args(args: Any, interrupt: bool = False, scenario: Any = None) -> Iterator[LiveStream | None]:
    """The :class:`LiveStream` the ``--live`` options ask for (None without ``--live``): it waits
    for the first client to subscribe, prints where to connect, and is closed on exit
    (``interrupt``: see :class:`LiveStream`; ``scenario``: advertised before the URL is printed)."""
    if not getattr(args, "live", False):
        yield None
        return
    stream = LiveStream(host=args.host, port=args.port, rate=args.rate,
                        backlog=getattr(args, "backlog", DEFAULT_BACKLOG), wait_for_client_s=None, interrupt=interrupt)
    try:
        if scenario is not None:
            stream.prepare(scenario)
        print(f"live: {stream.url} (Foxglove: Open connection > Foxglove WebSocket, or {stream.app_url()}); "
              "layout: `ftnav layout --out ftnav.json`; waiting for a client to subscribe, Ctrl-C stops",
              flush=True)
        yield stream
    finally:
        stream.close(linger_s=getattr(args, "linger", LINGER_S))
