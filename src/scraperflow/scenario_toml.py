"""Writing a scenario as an editable TOML document with units in comments (``scraperflow scenario``).

The reader is :func:`scraperflow.scenario.load_scenario`; a written document reads back to the
same scenario.
"""

from __future__ import annotations

import math
from typing import Any

from scraperflow.scenario import Scenario, unit_of


def _toml_value(v: Any):
    """A tomlkit item of a scenario value (strings escaped by tomlkit: newlines, quotes, unicode)."""
    import tomlkit

    if isinstance(v, float) and not math.isfinite(v):
        raise ValueError("non-finite value in scenario")
    if isinstance(v, (list, tuple)):
        arr = tomlkit.array()
        arr.extend(_toml_value(x) for x in v)
        return arr
    if isinstance(v, (bool, int, float, str)):
        return tomlkit.item(v)
    raise TypeError(f"cannot write {type(v).__name__} to TOML")


def _comment_text(text: str) -> str:
    return " ".join(str(text).split())  # a TOML comment is one line


def scenario_to_toml(scenario: Scenario) -> str:
    """Serialise a scenario as an editable TOML document with units in comments.

    Written with tomlkit, so that every string (a ``description`` with newlines, quotes,
    backslashes or any unicode) is escaped correctly and the document reads back with
    :func:`load_scenario` to the same scenario.
    """
    import tomlkit

    data = scenario.model_dump(mode="json")
    doc = tomlkit.document()
    doc.add(tomlkit.comment("scraperflow scenario. Every key carries its unit as a suffix; unknown keys are errors."))
    doc.add(tomlkit.comment("Omitted keys take the case-study defaults (docs/model.md §11)."))
    doc.add(tomlkit.comment("To switch the transport model edit coal.transport_model alone: the keys only the other "
                            "model reads are then ignored, with a warning."))
    sections = []
    for key, value in data.items():
        if isinstance(value, dict):
            sections.append((key, value))
        else:
            doc.add(key, _toml_value(value))
    for name, section in sections:
        table = tomlkit.table()
        fields = type(getattr(scenario, name)).model_fields
        def _is_aot(v):
            return isinstance(v, list) and bool(v) and all(isinstance(x, dict) for x in v)

        for key, value in sorted(section.items(), key=lambda kv: _is_aot(kv[1])):  # tables of tables last
            if value is None:
                table.add(tomlkit.comment(f"{key} =   (unset: derived / not used)"))
                continue
            if _is_aot(value):
                aot = tomlkit.aot()  # e.g. [[cycle.stages]]: unset keys are left out
                for entry in value:
                    t = tomlkit.table()
                    for k, v in entry.items():
                        if v is not None:
                            t.add(k, _toml_value(v))
                    aot.append(t)
                table.add(key, aot)
                continue
            item = _toml_value(value)
            desc = fields[key].description
            unit = unit_of(key)
            comment = ", ".join(x for x in (f"[{unit}]" if unit != "-" else "", desc or "") if x)
            if comment:
                item.comment(_comment_text(comment))
                item.trivia.comment_ws = "  "
            table.add(key, item)
        if name == sections[0][0]:
            doc.add(tomlkit.nl())  # tomlkit separates the following tables itself
        doc.add(name, table)
    return tomlkit.dumps(doc)
