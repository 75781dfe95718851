"""Settings of the behaviours: line following, patch handling, delivery, stop condition, guards.

The mission file's sections of the same names; composed by missions/schema.py.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field

from perception.config import Band

Positive = Annotated[float, Field(gt=0.0)]
NonNegative = Annotated[float, Field(ge=0.0)]


class Strict(BaseModel):
    """Unknown keys are errors (a typo is never silently ignored); settings never change once read."""

    model_config = ConfigDict(extra="forbid", frozen=True)


class Controller(Strict):
    kind: Literal["p", "pd", "pid"] = Field("p", description="Line controller type.")
    kp: NonNegative = Field(description="rad/s per unit of line error (line_following.error: a metre or a pixel).")
    ki: NonNegative = Field(0.0, description="rad/s per unit of error times seconds.")
    kd: NonNegative = Field(0.0, description="rad/s per unit of error per second.")
    max_angular: Positive = Field(1.0, description="Clamp on the controller's angular command, rad/s.")


class LineSearch(Strict):
    """Where to look for a lost line before giving up (a gap in the tape, a turn too sharp, a slip)."""

    back_up_m: NonNegative = Field(
        0.3, description="Reverse at most this far, towards where the line was last seen (odometry)."
    )
    speed: Annotated[float, Field(gt=0.0, le=0.26)] = Field(0.05, description="Reversing speed, m/s.")
    sweep_deg: Annotated[float, Field(gt=0.0, le=180.0)] = Field(
        90.0, description="Then turn in place up to this far each way, first to the side the line was last seen on."
    )
    angular_speed: Annotated[float, Field(gt=0.0, le=1.82)] = Field(0.6, description="Sweep turn rate, rad/s.")
    ahead_m: NonNegative = Field(
        0.5, description="Last, drive this far straight on from where the line was last seen (a longer gap); "
        "where the tape bent (lost_line.follow_bend), along its arc."
    )
    sweep_ahead_m: NonNegative = Field(
        0.3, description="Where the tape ran straight, that drive on stops this far on (from where the search "
        "began) to sweep, sweep_deg each way, before going on: a gap where a straight meets a curve hides the "
        "turn, and the tape past it lies off to one side, out of view straight on. 0: no sweep on the way."
    )


class LostLine(Strict):
    speed: NonNegative = Field(0.02, description="Speed while the line is lost (straight ahead), m/s.")
    follow_bend: bool = Field(
        True, description="While lost, drive on along the arc the tape bent along before it (the circle through "
        "where the camera saw it, 0.04-0.16 m before the loss, in the odometry frame), not straight: a gap in "
        "a corner is crossed along the corner; a search's second drive on there follows the same arc. Where "
        "the tape ran straight (bent less than 0.5 /m): straight ahead, as without it."
    )
    timeout_s: Positive = Field(
        3.0, description="After this long lost: search if `search` is set, else the mission fails (robot stopped)."
    )
    search: LineSearch | None = Field(
        None, description="Search for the line after timeout_s; the mission fails, robot stopped, if it is not found."
    )


class LookAhead(Strict):
    """Slow down where the camera sees the curve coming: the tape's bend between the line band and a band
    nearer the top of the image (farther ahead on the floor)."""

    band: Band = Field(Band(rows=[0.0, 0.2]), description="Image rows where the tape ahead is read "
                       "(the course camera's [0.0, 0.2]: 0.17-0.19 m ahead of the axle; the line band is ~0.08 m).")
    start_deg: NonNegative = Field(
        4.0, description="No slow-down while the tape ahead bends less than this from the robot's heading "
        "(a straight, with the controller's wobble)."
    )
    full_deg: Positive = Field(12.0, description="At this bend or more: curve_speed.")
    curve_speed: Annotated[float, Field(gt=0.0, le=0.26)] = Field(
        0.2, description="Speed on a curve the camera sees, m/s (linear in the bend from cruise_speed at start_deg)."
    )


class LineFollowing(Strict):
    controller: Controller = Field(description="The controller that turns line error into an angular command.")
    cruise_speed: Annotated[float, Field(gt=0.0, le=0.26)] = Field(description="Forward speed, m/s.")
    error: Literal["px", "m"] = Field(
        "px", description="'m': the line's sideways offset on the floor in metres, through robot.camera's optics "
        "and mount, so one set of gains holds for every lens and tilt; 'px': image columns from setpoint_px "
        "(the report's, tied to one camera)."
    )
    setpoint_px: NonNegative = Field(320.0, description="'px': image column where the line should be.")
    setpoint_m: float = Field(0.0, description="'m': where the line should be, metres left of the robot's centreline.")
    slow_down: NonNegative = Field(
        0.0, description="Reduce speed by this fraction at full-scale error (0 = constant speed)."
    )
    full_scale_m: Positive = Field(
        0.084, description="'m': the full-scale error, metres ('px': half the image width; 0.084 m is that for "
        "the course camera)."
    )
    lost_line: LostLine = Field(LostLine(), description="What to do when the line is not seen.")
    wheel_limit: bool = Field(
        False, description="Keep both wheels within the top speed: slow down so that |v|/max_linear + "
        "|w|/max_angular <= 1 (the turn keeps priority). A TurtleBot3's wheels top out at max_linear, so at the "
        "top speed any turn needs a slower robot; its backend would cut speed and turn alike, and the "
        "simulator does not limit the wheels at all."
    )
    hand_over: Literal["stop", "moving"] = Field(
        "stop", description="When another behaviour takes the wheels from the line follower (a patch read): "
        "'stop': zero them on the way out, for a tick; 'moving': leave them to the behaviour that has already "
        "commanded them this tick (stopped only if none did), so a patch is read on the move."
    )
    look_ahead: LookAhead | None = Field(
        None, description="'m' only: slow down before a curve the camera sees (the bend of the tape ahead); "
        "none: cruise_speed everywhere (less slow_down)."
    )


class PatchDetection(Strict):
    enter_frames: Annotated[int, Field(ge=1, le=30)] = Field(
        1, description="Consecutive colour readings needed before a patch counts as found."
    )
    clear_frames: Annotated[int, Field(ge=1, le=60)] = Field(
        1, description="Consecutive 'nothing' readings that end a patch."
    )


class DoubleCheck(Strict):
    speed: NonNegative = Field(description="Creep speed before the second reading, m/s.")
    duration_s: NonNegative = Field(description="How long to creep before the second reading.")
    readings: Annotated[int, Field(ge=1, le=30)] = Field(
        1, description="Frames read at the second reading (majority vote)."
    )


class Crossing(Strict):
    mode: Literal["timed", "until_clear"] = Field(
        description="'timed': drive straight for duration_s; 'until_clear': drive straight until the patch ends."
    )
    speed: Annotated[float, Field(gt=0.0, le=0.26)] = Field(description="Speed across the patch, m/s.")
    duration_s: Positive = Field(9.0, description="'timed': how long to drive.")
    max_distance_m: Positive = Field(1.5, description="'until_clear': fail if the patch has not ended after this far.")
    hold_heading: bool = Field(False, description="Hold the heading from odometry while crossing.")
    beyond_patch_m: NonNegative = Field(
        0.15, description="'until_clear': once the patch has ended, drive on this far looking for the line; then "
        "hand over to line following's lost-line handling (the search starts from the patch's end, where the "
        "tape left the patch). On a curve a straight crossing comes off the tape beside it."
    )


class Delivery(Strict):
    approach_speed: NonNegative = Field(0.0, description="Speed before the turn, m/s.")
    approach_s: NonNegative = Field(0.0, description="How long to drive before the turn.")
    turn_deg: Annotated[float, Field(gt=0.0, le=180.0)] = Field(90.0, description="Left turn angle.")
    angular_speed: Annotated[float, Field(gt=0.0, le=1.82)] = Field(description="Turn rate, rad/s.")
    turn_control: Literal["timed", "odometry"] = Field(
        "timed", description="'timed': angle/rate seconds; 'odometry': until the odometry heading is reached."
    )
    turn_decel: Positive | None = Field(
        None, description="'odometry': brake to the goal heading at this angular deceleration, rad/s^2 (the rate "
        "that still stops in the angle left: sqrt(2 decel angle)), so the turn runs at angular_speed until it "
        "must brake; keep it under the robot's limit (the Waffle Pi's wheels: ~7 rad/s^2) for the motor lag. "
        "None: slow down in proportion to the angle left (2.5 rad/s per rad)."
    )
    pause_s: NonNegative = Field(1.0, description="Pause facing the office.")
    depart_speed: NonNegative = Field(0.0, description="Speed after turning back, m/s.")
    depart_s: NonNegative = Field(0.0, description="How long to drive after turning back.")


class StopWhen(Strict):
    all_delivered: bool = Field(True, description="Finish when every target has been delivered.")
    laps: Positive | None = Field(None, description="Finish after this many laps (offices visited / map size).")
    time_s: Positive | None = Field(None, description="Finish after this many seconds.")


class LiftDetection(Strict):
    """A robot lifted and put down elsewhere (kidnapped) must not go on with its old belief."""

    max_tilt_deg: Annotated[float, Field(gt=0.0, le=90.0)] = Field(
        10.0, description="Lifted when the IMU says the body is tilted more than this from level."
    )
    max_accel_dev: Annotated[float, Field(gt=0.0, le=50.0)] = Field(
        2.5, description="... or when the measured acceleration differs from gravity (9.81) by more than this, m/s^2."
    )
    confirm_s: NonNegative = Field(0.1, description="The tilt or acceleration must last this long (a bump does not).")
    settle_s: Positive = Field(
        1.0, description="Put down again after this long level and still (half the limits); then the filter "
        "starts again from a uniform belief and delivers only after localization.min_updates new readings."
    )


class Safety(Strict):
    stale_frame_s: Positive = Field(0.5, description="Stop the robot when the newest frame is older than this.")
    reject_frozen_frames: bool = Field(
        False, description="Frames repeating the same image (from the second repeat on) are not new: a stuck "
        "camera driver republishes its last image with new stamps. Needs sensor noise, as every real camera has."
    )
    reject_corrupted_frames: bool = Field(
        False, description="Frames with rows of random bytes (a torn or garbled transfer) are not used."
    )
    lift: LiftDetection | None = Field(
        None, description="Stop the wheels while the robot is lifted (IMU tilt or acceleration) and re-localize "
        "from scratch once it is put down. Needs a backend with an IMU (turtlebot, sim); none: not watched."
    )
