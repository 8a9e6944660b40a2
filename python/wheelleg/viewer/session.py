"""The simulation behind `wheelleg view`, paced by the wall clock, with no window.

`Session` owns a `Simulation` whose command comes from the emulated DT7
(command_source="remote": DBUS frame every 14 ms → the core's RemoteMapper),
advances it by whole control periods, and keeps the run's Log. `Pacer` says
how much simulated time is due: real time × the chosen factor, never more
than MAX_LAG_S behind (a slow machine runs slower, and the overlay shows the
measured factor, rather than catching up in bursts).
"""

from __future__ import annotations

import collections
from dataclasses import dataclass
from pathlib import Path

from wheelleg.sim import Log, Simulation
from wheelleg.sim.metrics import MODE_CODES
from wheelleg.sim.simulation import DBUS_PERIOD_S, REMOTE_LINK_CODES
from wheelleg.viewer.remote_state import RemoteState

#: Real-time factors F11/F12 step through.
RATES = (0.125, 0.25, 0.5, 1.0, 2.0)
#: Simulated time allowed to lag the wall clock before the pacer lets it go, s.
MAX_LAG_S = 0.1
#: Wall time over which the real-time factor is measured, s.
RTF_WINDOW_S = 2.0

_MODE_NAMES = {v: k for k, v in MODE_CODES.items()}
_LINK_NAMES = {v: k for k, v in REMOTE_LINK_CODES.items()}


class Pacer:
    """Simulated time due at wall time t: (t − t0) × rate since the last anchor; paused: none."""

    def __init__(self, rate: float = 1.0) -> None:
        if rate not in RATES:
            raise ValueError(f"real-time factor must be one of {', '.join(map(str, RATES))}, got {rate!r}")
        self.rate = rate
        self.paused = False
        self._anchor: tuple[float, float] | None = None  # (wall s, sim s)
        self._samples: collections.deque[tuple[float, float]] = collections.deque()

    def due_s(self, wall_s: float, sim_s: float) -> float:
        """Simulated seconds to run now (≥ 0)."""
        self._samples.append((wall_s, sim_s))
        while len(self._samples) > 2 and wall_s - self._samples[0][0] > RTF_WINDOW_S:
            self._samples.popleft()
        if self.paused:
            self._anchor = None
            return 0.0
        if self._anchor is None:
            self._anchor = (wall_s, sim_s)
        target = self._anchor[1] + (wall_s - self._anchor[0]) * self.rate
        if target - sim_s > MAX_LAG_S:  # behind: forget the debt beyond MAX_LAG_S
            self._anchor = (wall_s, sim_s + MAX_LAG_S)
            target = sim_s + MAX_LAG_S
        return max(0.0, target - sim_s)

    def measured(self) -> float:
        """Simulated s per wall s over the last RTF_WINDOW_S (0 while paused or before two samples)."""
        if len(self._samples) < 2:
            return 0.0
        (w0, s0), (w1, s1) = self._samples[0], self._samples[-1]
        return (s1 - s0) / (w1 - w0) if w1 > w0 else 0.0

    def set_rate(self, rate: float) -> None:
        self.rate, self._anchor = rate, None

    def restart(self) -> None:
        """Simulated time started over (a reset): new anchor, new measurement."""
        self._anchor = None
        self._samples.clear()

    def step_rate(self, up: bool) -> None:
        i = RATES.index(self.rate) + (1 if up else -1)
        self.set_rate(RATES[max(0, min(len(RATES) - 1, i))])

    def toggle_pause(self) -> None:
        self.paused, self._anchor = not self.paused, None


@dataclass(frozen=True)
class Status:
    """What the overlay shows of the last control period."""

    time_s: float
    mode: str
    enable: bool
    speed_cmd_m_s: float
    yaw_rate_cmd_rad_s: float
    l0_m: tuple[float, float]
    support_n: tuple[float, float]
    link: str

    @classmethod
    def from_log(cls, log: Log) -> Status:
        tel = log.telemetry
        link = log["remote_link"][-1]
        return cls(
            float(log.time_s[-1]),
            _MODE_NAMES.get(round(float(tel("mode")[-1])), "?"),
            bool(log.command("enable")[-1]),
            float(log.command("speed_m_s")[-1]),
            float(log.command("yaw_rate_rad_s")[-1]),
            (float(tel("l0_m_l")[-1]), float(tel("l0_m_r")[-1])),
            (float(tel("support_n_l")[-1]), float(tel("support_n_r")[-1])),
            _LINK_NAMES.get(float(link), "?"),
        )

    def lines(self) -> list[tuple[str, str]]:
        return [
            ("time", f"{self.time_s:.2f} s"),
            ("mode", self.mode),
            ("enable", "on" if self.enable else "off"),
            ("remote link", self.link),
            ("speed / yaw cmd", f"{self.speed_cmd_m_s:+.2f} m/s  {self.yaw_rate_cmd_rad_s:+.2f} rad/s"),
            ("L0 left / right", f"{self.l0_m[0]:.3f} / {self.l0_m[1]:.3f} m"),
            ("F_N left / right", f"{self.support_n[0]:.1f} / {self.support_n[1]:.1f} N"),
        ]


class Session:
    """The robot in a scene, driven by a RemoteState, advanced in whole control periods."""

    def __init__(
        self,
        scene: str | Path = "scene.xml",
        keyframe: str = "standing",
        seed: int = 0,
        noise: bool = True,
        keep_log: bool = False,
    ):
        self.sim = Simulation(scene, seed=seed, noise=noise, command_source="remote")
        self.keyframe = keyframe
        self.remote = RemoteState()
        self.sim.reset(keyframe)
        #: one DBUS frame of whole control periods (the single-step size), s
        self.frame_s = max(1, round(DBUS_PERIOD_S / self.sim.period_s)) * self.sim.period_s
        self._logs: list[Log] | None = [] if keep_log else None
        self._online = True
        self.status: Status | None = None

    def reset(self) -> None:
        """Back to the start pose with the remote at power-up (switches down: disarmed until S2 is seen down)."""
        self.sim.reset(self.keyframe)
        self.remote = RemoteState()
        self._online = True

    def send_remote(self, online: bool = True) -> None:
        """Hand the remote's state to the emulated receiver (online=False: the receiver gets no frames)."""
        if online != self._online:
            self.sim.set_remote_online(online)
            self._online = online
        self.remote.move_switches(self.sim.time_s, self.frame_s)
        self.sim.set_remote(**self.remote.fields())

    def advance(self, duration_s: float) -> int:
        """Run the whole control periods in duration_s; returns how many ran."""
        n = int(duration_s / self.sim.period_s + 1e-9)
        if n == 0:
            return 0
        log = self.sim.run(n * self.sim.period_s)
        if self._logs is not None:
            self._logs.append(log)
        self.status = Status.from_log(log)
        return n

    def log(self) -> Log | None:
        """Everything that ran since the start (None without keep_log or before the first period)."""
        return Log.concat(self._logs) if self._logs else None
