"""The JSON Schema of mission files, for editors (completion, hover help, red squiggles).

Generated from :mod:`missions.schema`, so it cannot drift from what the loader accepts.
It checks the shape of a file (keys, types, ranges, choices); the cross-field checks of
:mod:`missions.checks` (targets on the map, tables summing to 1, known colours) still need
``mission check``.
"""

from __future__ import annotations

from typing import Any

from missions.schema import Mission

DIALECT = "https://json-schema.org/draft/2020-12/schema"


def mission_json_schema() -> dict[str, Any]:
    """The schema as a dict, with the dialect, a title and a description at the top."""
    schema = Mission.model_json_schema(mode="validation")
    return {
        "$schema": DIALECT,
        "title": "mission-runner mission file",
        "description": "A delivery mission for run-mission (see README.md). Cross-field rules "
        "(targets on the map, probability tables summing to 1) are checked by `mission check`.",
        **{k: v for k, v in schema.items() if k not in ("title", "description")},
    }
