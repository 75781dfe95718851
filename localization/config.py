"""Settings of the Bayes filter over offices: the state and measurement models, when to deliver.

The mission file's ``localization`` section; composed by missions/schema.py.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field

Probability = Annotated[float, Field(ge=0.0, le=1.0)]


class Strict(BaseModel):
    """Unknown keys are errors (a typo is never silently ignored); settings never change once read."""

    model_config = ConfigDict(extra="forbid", frozen=True)


class StateModel(Strict):
    offsets: list[int] = Field(
        [-1, 0, 1], min_length=1, description="Office displacements d in p(x_k+1 = x_k + d | u)."
    )
    forward: list[Probability] = Field(description="p(d | u=+1) for each offset (driving forward).")
    stay: list[Probability] = Field(description="p(d | u=0) for each offset.")
    backward: list[Probability] = Field(description="p(d | u=-1) for each offset.")


class Mismatch(Strict):
    """Notice when readings contradict the belief (the robot was moved, or the belief is wrong).

    A likelihood test on each reading: its predicted probability p(z | readings so far) against
    the probability a reading has on average under the same belief.
    """

    min_evidence_ratio: Annotated[float, Field(gt=0.0, lt=1.0)] = Field(
        0.15, description="A reading is a mismatch when its predicted probability is below this fraction of the "
        "expected one (about 0.1 or less: a confident belief that reads a colour it says is not there)."
    )
    relocalize_mix: Annotated[float, Field(gt=0.0, le=1.0)] = Field(
        0.5, description="On a mismatch, mix this much uniform belief in (1 = start again from uniform); "
        "deliveries then wait for `min_updates` readings without a mismatch."
    )


class Direction(Strict):
    """Notice when the robot drives the loop the other way round, and turn round.

    A robot put down facing the wrong way follows the tape just as well but reads the colours in
    reverse order: every reading contradicts the belief, and it circles without delivering. The
    test (localization/direction.py) is a Bayes factor between the state model's kernel for the
    control and the same kernel mirrored, over the last ``window`` readings.
    """

    window: Annotated[int, Field(ge=2, le=50)] = Field(
        10, description="Readings the test looks at: the latest this many (the verdict waits for a full window)."
    )
    bayes_factor: Annotated[float, Field(gt=1.0, le=1e12)] = Field(
        1e5, description="Turn round when the window, or the running sum of the readings since put down (Page's "
        "test: never below 0), is this many times likelier driven the other way. 1e5 over 10 readings on lab.yaml's "
        "map: no false turn in 2000 three-lap sequences driven the right way with 10% of readings wrong (11 with 20% "
        "wrong and 5% missed), and found in 500 of 500 driven the wrong way (benchmarks/wrong_way.py)."
    )
    angular_speed: Annotated[float, Field(gt=0.0, le=1.82)] = Field(
        1.5, description="Rate of the 180-degree turn in place (odometry), rad/s."
    )
    put_down_along: Annotated[float, Field(gt=0.0, le=1.0)] = Field(
        0.5, description="How likely the robot was put down facing the map's way round. A delivery needs to be "
        "deliver_confidence sure of the office and of the direction together, so at 0.5 the first delivery waits "
        "until the readings (and distances) say which way round; 1 trusts the put-down direction (the colours-only "
        "filter then delivered falsely in 8 of 40 drawn labs put down against the map)."
    )


class Odometry(Strict):
    """The distance driven between patches in the filter (localization/odometry.py).

    With it, the prediction at each reading weighs how many offices the distance driven since
    the last accepted reading covers on the spacing map (0, 1, 2: the state model's offsets),
    and whether the reading is not an office at all (a stain): a missed patch is predicted and a
    stain between offices is not counted. Off (colours alone) if the section is unset.
    """

    spacing_m: list[Annotated[float, Field(gt=0.0)]] | Literal["world", "calibration"] = Field(
        description="Along-loop distance from each office's patch to the next one's, metres, in map order "
        "(the last to the first closes the loop), as measured on the floor; or 'world': the simulated "
        "world's own patch positions (`sim.world`; for simulator runs); or 'calibration': the distances "
        "the wheels drove between patches on the calibration lap (`colours.file`, from `mission calibrate` "
        "on the robot or in the simulator)."
    )
    sigma_floor_m: Annotated[float, Field(gt=0.0, le=1.0)] = Field(
        0.04, description="Odometry error that does not grow with distance (where on the patch the reading "
        "was taken), metres, one standard deviation."
    )
    sigma_fraction: Annotated[float, Field(ge=0.0, le=1.0)] = Field(
        0.04, description="Odometry error per metre driven (wheel slip, the axle cutting the corners the "
        "camera follows), one standard deviation; added in quadrature to `sigma_floor_m`."
    )
    search_sigma_m: Annotated[float, Field(ge=0.0, le=5.0)] = Field(
        0.1, description="Further error, metres, when a line search drove the robot since the last reading."
    )
    not_an_office_prior: Annotated[float, Field(gt=0.0, lt=1.0)] = Field(
        0.02, description="Prior probability that a patch reading is not an office (a stain on the floor)."
    )
    not_an_office_above: Annotated[float, Field(gt=0.0, lt=1.0)] = Field(
        0.5, description="A reading whose posterior probability of not being an office is above this is not used: "
        "belief and distance stay as the last office left them."
    )
    contradiction_sigmas: Annotated[float, Field(gt=0.0, le=10.0)] = Field(
        3.5, description="The distance driven fits an office when some offset of the state model lies within this "
        "many standard deviations of it; it contradicts the belief (re-localize, as for a contradicting colour, with "
        "`localization.mismatch`) when it fits less than `mismatch.min_evidence_ratio` of the belief. A patch entered "
        "a little off (at an angle after a search: 2-3 sigmas) is not a contradiction; a robot carried elsewhere is."
    )
    second_look_above: Annotated[float, Field(gt=0.0, lt=1.0)] = Field(
        0.05, description="A reading taken as an office whose probability of not being one is above this is "
        "looked at again with the next reading: if the two fit better with it as a stain (the belief and the "
        "distance as before it), it is taken back. Such a reading never starts a delivery."
    )
    max_not_an_office: Annotated[int, Field(ge=1, le=10)] = Field(
        2, description="After this many readings in a row judged not an office, the next one is used on its "
        "colour alone (the odometry may have slipped, or the robot been carried)."
    )


class Localization(Strict):
    state_model: StateModel = Field(description="p(x_k+1 | x_k, u) for u in {-1, 0, +1}.")
    measurement_model: dict[str, dict[str, Probability]] | Literal["calibration"] = Field(
        description="p(z | x): for each true colour x, the probability of each reading z "
        "(every colour and 'nothing'); each row sums to 1. Or 'calibration': the smoothed confusion "
        "matrix learned by `mission calibrate` (needs colours.method: calibrated)."
    )
    control: Literal["forward", "stay", "backward"] = Field(
        "forward", description="The input u applied at each patch (the robot drives forward)."
    )
    prior: Literal["uniform", "start"] = Field(
        "uniform", description="Initial belief: uniform, or concentrated on `map.start_before`."
    )
    start_confidence: Probability = Field(0.5, description="With prior 'start': belief mass on the start office.")
    deliver_confidence: Probability = Field(0.5, description="Deliver only when the best office has more than this belief (the report: conf > 0.5).")
    min_updates: Annotated[int, Field(ge=0)] = Field(0, description="Deliver only after this many patch readings.")
    uniform_mix: Annotated[float, Field(ge=0.0, lt=1.0)] = Field(
        0.0, description="Mix this much uniform belief in after each update, so a wrong belief can recover."
    )
    odometry: Odometry | None = Field(
        None, description="Use the distance driven between patches against a spacing map (off if unset: colours alone)."
    )
    mismatch: Mismatch | None = Field(
        None, description="Re-localize when a reading contradicts the belief, instead of delivering on it (off if unset)."
    )
    direction: Direction | None = Field(
        None, description="Turn round when the colours come in the reverse of the map's order (off if unset)."
    )
