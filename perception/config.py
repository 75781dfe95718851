"""Settings of perception: how colours are read and classified, how the line is found.

The mission file's ``colours`` and ``perception`` sections are these models; the mission
layer composes them (missions/schema.py) and turns validation errors into file:line:column.
"""

from __future__ import annotations

from typing import Annotated, Literal, Union

from pydantic import BaseModel, ConfigDict, Field

Probability = Annotated[float, Field(ge=0.0, le=1.0)]
Channel = Annotated[float, Field(ge=0.0, le=255.0)]
RGB = Annotated[list[Channel], Field(min_length=3, max_length=3, description="[R, G, B], 0-255")]
Range = Annotated[list[Channel], Field(min_length=2, max_length=2, description="[low, high], inclusive")]
Positive = Annotated[float, Field(gt=0.0)]
NonNegative = Annotated[float, Field(ge=0.0)]


class Strict(BaseModel):
    """Unknown keys are errors (a typo is never silently ignored); settings never change once read."""

    model_config = ConfigDict(extra="forbid", frozen=True)


class Box(Strict):
    r: Range = Field(description="Accepted red range [low, high], inclusive.")
    g: Range = Field(description="Accepted green range [low, high], inclusive.")
    b: Range = Field(description="Accepted blue range [low, high], inclusive.")


class ThresholdColours(Strict):
    """The report's Table 1: RGB boxes tried in the order listed; first match wins."""

    method: Literal["thresholds"] = Field(description="RGB box thresholds, first match in listed order.")
    classes: dict[str, Box] = Field(min_length=1, description="Colour name -> RGB box.")


class Reference(Strict):
    rgb: RGB = Field(description="Mean RGB of this class as the camera sees it under calibration light.")


class NearestColours(Strict):
    """Nearest reference colour after normalising by the floor colour seen at the time."""

    method: Literal["nearest"] = Field(description="Nearest reference colour with a reject distance.")
    floor: RGB = Field(description="Floor colour as the camera sees it when the references were taken.")
    line: RGB = Field(description="Line (tape) colour as the camera sees it.")
    classes: dict[str, Reference] = Field(min_length=1, description="Colour name -> reference colour.")
    max_distance: Positive = Field(
        40.0, description="Readings farther than this (RGB units, after normalisation) from every class are 'nothing'."
    )
    margin: NonNegative = Field(
        0.0,
        description="The nearest class must be closer than the second by this much, else 'nothing' "
        "(stops a reading that straddles two colours from becoming a confident wrong colour).",
    )
    track_floor: bool = Field(
        True, description="Follow slow lighting drift by tracking the floor colour between patches."
    )
    floor_tracking_rate: Probability = Field(0.05, description="EMA rate of the floor tracker per reading.")


class CalibratedColours(Strict):
    """Per-colour models learned by `mission calibrate`, in a space normalised by floor and tape.

    The mission loader reads the calibration file into a
    :class:`perception.calibrated.LoadedCalibration`, whose colours are the classes. See perception/calibrated.py for the decision rule.
    """

    method: Literal["calibrated"] = Field(description="Calibrated per-colour models with a reject decision.")
    file: str = Field(description="Calibration file written by `mission calibrate`, relative to the mission file.")
    track_floor: bool = Field(
        True, description="Follow lighting drift by tracking the floor and tape colours between patches."
    )
    floor_tracking_rate: Probability = Field(
        0.05, description="EMA rate of the floor and tape trackers per reading (a light step is followed faster)."
    )
    reject_distance: Positive | None = Field(
        None, description="Override the calibration's reject gate (standard deviations from the nearest colour)."
    )
    margin: NonNegative | None = Field(
        None, description="Override the calibration's margin (standard deviations the best colour must win by)."
    )


ColourSpec = Annotated[Union[ThresholdColours, NearestColours, CalibratedColours], Field(discriminator="method")]


# ------------------------------------------------------------------- perception


class Band(Strict):
    rows: Annotated[list[Annotated[float, Field(ge=0.0, le=1.0)]], Field(min_length=2, max_length=2)] = Field(
        description="[top, bottom] of the band as fractions of the image height (0 = top)."
    )


class LineDetector(Strict):
    method: Literal["column", "robust"] = Field(
        "robust",
        description="'column': the report's darkest column of the band mean (integer pixel); "
        "'robust': sub-pixel centroid of dark, unsaturated pixels with lost-line detection.",
    )
    band: Band = Field(Band(rows=[0.85, 1.0]), description="Image rows used to find the line.")
    smoothing_px: Annotated[int, Field(ge=1, le=101)] = Field(10, description="Moving-average width over columns.")
    min_contrast: NonNegative = Field(
        25.0, description="'robust': the line must be this much darker (grey levels) than the floor, else lost."
    )
    max_chroma: NonNegative = Field(
        45.0, description="'robust': pixels more saturated than this (max-min RGB) are patch, never line."
    )
    white_balance: bool = Field(
        True, description="'robust': where no line shows, look again with the band's colours balanced on "
        "its floor (a colour cast makes the grey floor look saturated). Frames showing the line are unchanged."
    )


class ColourReading(Strict):
    band: Band = Field(Band(rows=[0.4, 0.6]), description="Image rows averaged for the colour reading.")


class Perception(Strict):
    line: LineDetector = Field(LineDetector(), description="How the line position is found.")
    colour: ColourReading = Field(ColourReading(), description="Where the patch colour is read.")
