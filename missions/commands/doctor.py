"""``mission doctor MISSION.yaml``: check the robot's hardware before a run, and say what to fix.

The checks belong to the backend (the backend table names them: hal/real/diagnose.py for
the TurtleBot3 and the XM430 pair); they talk to the devices directly, not through a running
backend, and never move the robot. This module runs them and prints the report.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from hal.real.diagnose import FAIL, SKIP
from missions.backends import backend_entry
from missions.loader import LoadedMission


@dataclass(frozen=True)
class Finding:
    status: str
    check: str
    detail: str
    fix: str = ""


@dataclass
class DoctorReport:
    mission: str
    backend: str
    port: str
    findings: list[Finding] = field(default_factory=list)

    @property
    def problems(self) -> list[Finding]:
        return [f for f in self.findings if f.status == FAIL]

    @property
    def checked(self) -> bool:
        """Whether anything was checked at all (a simulator mission has no robot to check)."""
        return any(f.status != SKIP for f in self.findings)

    @property
    def exit_code(self) -> int:
        """0 ready, 1 problems to fix, 2 nothing checked (never 'ready' for a robot nobody looked at)."""
        return 1 if self.problems else 0 if self.checked else 2

    def add(self, status: str, check: str, detail: str, fix: str = "") -> bool:
        self.findings.append(Finding(status, check, detail, fix))
        return status != FAIL

    def render(self) -> str:
        lines = [f"mission doctor: {self.mission} (robot.backend {self.backend}, port {self.port})"]
        width = max((len(f.check) for f in self.findings), default=0)
        for f in self.findings:
            lines.append(f"  {f.status:<5} {f.check:<{width}}  {f.detail}")
            if f.fix:
                lines.append(f"  {'':<5} {'':<{width}}  fix: {f.fix}")
        n = len(self.problems)
        if not self.checked:
            lines.append("nothing checked: there is no robot to check (not ready for a robot run)")
            return "\n".join(lines)
        lines.append("ready: every check passed" if not n else
                     f"{n} problem{'s' if n > 1 else ''} to fix before a run")
        return "\n".join(lines)


def run_doctor(mission: LoadedMission, *, port: str | None = None, camera: int | str | None = None) -> DoctorReport:
    """Check the devices of the mission's backend (the backend table says how), never moving the robot."""
    robot = mission.spec.robot
    report = DoctorReport(str(mission.path), robot.backend, port or robot.port)
    entry = backend_entry(mission)
    diagnose = entry.diagnoser()
    if diagnose is None:
        report.add(SKIP, "robot", f"robot.backend is '{robot.backend}': there is no robot to check",
                   "set robot.backend to turtlebot or dynamixel in the mission")
        return report
    diagnose(report, robot, report.port, camera if camera is not None else robot.camera.source)
    return report
