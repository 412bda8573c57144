"""The names of CommonRoad scenario files (imports nothing, so the command line can check a
``--scenario`` argument without loading the reader)."""

from __future__ import annotations

SCENARIO_SUFFIXES = (".xml", ".xml.gz")  # .xml.gz: gzip-compressed


def is_scenario_name(name: str) -> bool:
    """A CommonRoad file's name: .xml, or .xml.gz."""
    return name.lower().endswith(SCENARIO_SUFFIXES)
