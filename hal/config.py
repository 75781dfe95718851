"""Settings of the robot backends: serial link, camera device, watchdogs.

The mission file's ``robot`` section; composed by missions/schema.py.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field

Positive = Annotated[float, Field(gt=0.0)]


class Strict(BaseModel):
    """Unknown keys are errors (a typo is never silently ignored); settings never change once read."""

    model_config = ConfigDict(extra="forbid", frozen=True)


class CameraDevice(Strict):
    source: int | str = Field(
        0, description="Device index, /dev/videoN, GStreamer pipeline, video file, or image folder "
        "(a relative file or folder is taken from the mission's folder)."
    )
    width: Annotated[int, Field(ge=16, le=4096)] = Field(640, description="Requested image width, pixels.")
    height: Annotated[int, Field(ge=16, le=4096)] = Field(480, description="Requested image height, pixels.")
    fps: Positive = Field(30.0, description="Requested frame rate, frames per second.")
    timeout_s: Annotated[float, Field(gt=0.0, le=30.0)] = Field(
        2.0, description="The first frame must arrive within this; a camera silent this long ends the run (robot stopped)."
    )
    loop: bool = Field(
        False, description="Replays (video file or image folder): start again at the end instead of ending the run."
    )


class Reconnect(Strict):
    first_delay_s: Positive = Field(
        0.1, description="Wait before the first reconnect attempt after the serial link drops; doubles after each failure."
    )
    max_delay_s: Positive = Field(1.0, description="Longest wait between two reconnect attempts.")
    give_up_s: Positive = Field(
        5.0, description="End the run (robot stopped) if the link is not back after this many seconds."
    )


class RobotSpec(Strict):
    backend: Literal["sim", "turtlebot", "dynamixel"] = Field(
        "sim", description="Which backend runs the mission; `--sim` on the command line forces 'sim'."
    )
    port: str = Field("/dev/ttyACM0", description="Serial port of the OpenCR (or U2D2).")
    baudrate: Annotated[int, Field(ge=9600)] = Field(1_000_000, description="Serial baud rate of the OpenCR (or U2D2).")
    camera: CameraDevice = Field(CameraDevice(), description="The robot's camera.")
    heartbeat_s: Annotated[float, Field(gt=0.0, le=0.25)] = Field(
        0.1, description="turtlebot: OpenCR heartbeat period (the firmware stops the wheels after 0.5 s without one)."
    )
    command_timeout_s: Annotated[float, Field(ge=0.1, le=0.5)] = Field(
        0.4, description="Our command watchdog: send zero when the tree has not commanded the wheels for this long."
    )
    min_battery_v: Annotated[float, Field(ge=0.0, le=16.8)] = Field(
        11.0, description="Refuse to start below this battery voltage (Waffle Pi: 3-cell LiPo, 11.1 V nominal)."
    )
    heading: Literal["imu", "wheels"] = Field(
        "imu", description="turtlebot: odometry heading from the OpenCR's IMU yaw or from the wheels (dynamixel: wheels)."
    )
    release_torque_on_exit: bool = Field(
        True, description="Switch motor torque off after the final zero command (the wheels then turn freely)."
    )
    wheel_ids: Annotated[list[Annotated[int, Field(ge=0, le=252)]], Field(min_length=2, max_length=2)] = Field(
        [1, 2], description="dynamixel: DYNAMIXEL IDs of the [left, right] XM430 wheel motors."
    )
    bus_watchdog_s: Annotated[float, Field(ge=0.02, le=2.54)] = Field(
        0.2, description="dynamixel: the motors' own Bus Watchdog: they stop if no packet arrives for this long."
    )
    serial_timeout_s: Annotated[float, Field(gt=0.0, le=1.0)] = Field(
        0.05, description="Wait this long for a status packet before retrying the transaction."
    )
    retries: Annotated[int, Field(ge=0, le=10)] = Field(
        2, description="Retries of a timed-out or corrupt transaction before the link counts as lost."
    )
    reconnect: Reconnect = Field(Reconnect(), description="Reconnecting when the serial link drops (robot stopped meanwhile).")
