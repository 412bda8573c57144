"""The committed scenario set (results/commonroad/benchmark/set/): every file is the one its
SOURCES.csv row names (the git blob sha1 of its uncompressed bytes), nothing is unlisted, each
repository's licence text is there and says the licence the rows give, the gzip files carry no
name or time (``gzip -9 -n``: the same bytes wherever they are made), the set stays small, and
its .xml.gz files read as their .xml does."""

from __future__ import annotations

import csv
import gzip
import hashlib
from pathlib import Path

import pytest

from hrl_mujoco.envs.commonroad.reader import read_scenario

SET = Path(__file__).resolve().parents[1] / "results" / "commonroad" / "benchmark" / "set"
PARTS = ("real", "bsd")
COLUMNS = ["file", "repository", "commit", "path", "blob_sha1", "licence"]
MAX_BYTES = 50 * 1000 ** 2
# phrases of each licence's text (its LICENSE file as the repository holds it)
LICENCE_PHRASES = {
    "GPL-3.0": ("GNU GENERAL PUBLIC LICENSE", "Version 3, 29 June 2007"),
    "BSD-3-Clause": ("Redistribution and use in source and binary forms",
                     "Neither the name of the copyright holder"),
}
# one file of each part, read in the test below
READ = {"real": "USA_US101-3_3_T-1.xml.gz", "bsd": "DEU_Flensburg-15_1_T-1.xml.gz"}


def rows(part: str) -> list[dict[str, str]]:
    with open(SET / part / "SOURCES.csv", newline="") as f:
        reader = csv.DictReader(f)
        assert reader.fieldnames == COLUMNS
        return list(reader)


def blob_sha1(data: bytes) -> str:
    """git's object name of a file with these bytes (``git hash-object``)."""
    return hashlib.sha1(b"blob %d\0" % len(data) + data).hexdigest()


@pytest.mark.parametrize("part", PARTS)
def test_every_file_is_the_blob_its_row_names(part):
    listed = rows(part)
    assert listed, f"{part}/SOURCES.csv lists no file"
    for row in listed:
        gz = (SET / part / row["file"]).read_bytes()
        assert gz[:2] == b"\x1f\x8b", row["file"]
        assert gz[3] & 0x08 == 0 and gz[4:8] == b"\0\0\0\0", \
            f"{row['file']}: gzip header holds a name or a time (make it with gzip -9 -n)"
        assert blob_sha1(gzip.decompress(gz)) == row["blob_sha1"], row["file"]
        assert row["file"] == Path(row["path"]).name + ".gz"
        assert len(row["commit"]) == 40 and row["licence"] in LICENCE_PHRASES, row


def test_nothing_is_unlisted_and_no_file_is_listed_twice():
    assert sorted(p.name for p in SET.iterdir()) == ["LICENSES", "README.md", *sorted(PARTS)]
    blobs = []
    for part in PARTS:
        names = [row["file"] for row in rows(part)]
        assert len(names) == len(set(names))
        assert sorted(p.name for p in (SET / part).iterdir()) == sorted([*names, "SOURCES.csv"])
        blobs += [row["blob_sha1"] for row in rows(part)]
    assert len(blobs) == len(set(blobs)), "a file's content is in the set twice"


def test_each_repository_has_its_licence_text():
    licences = {}
    for part in PARTS:
        for row in rows(part):
            assert licences.setdefault(row["repository"], row["licence"]) == row["licence"]
    texts = SET / "LICENSES"
    assert sorted(p.name for p in texts.iterdir()) == \
        sorted(repo.split("/")[1] + ".txt" for repo in licences)
    for repo, licence in licences.items():
        text = " ".join((texts / (repo.split("/")[1] + ".txt")).read_text().split())
        for phrase in LICENCE_PHRASES[licence]:
            assert phrase in text, f"{repo}: its licence text is not {licence}'s"


def test_the_set_stays_under_50_mb():
    assert sum(p.stat().st_size for p in SET.rglob("*") if p.is_file()) < MAX_BYTES


@pytest.mark.parametrize("part", PARTS)
def test_a_gz_file_reads_as_its_xml(part, tmp_path):
    gz = SET / part / READ[part]
    xml = tmp_path / gz.name.removesuffix(".gz")
    xml.write_bytes(gzip.decompress(gz.read_bytes()))
    from_gz, from_xml = read_scenario(gz), read_scenario(xml)
    assert from_gz.scenario_id == xml.stem
    assert from_gz.obstacles
    for name in ("scenario_id", "dt", "start", "last_time_step", "goal_window"):
        assert getattr(from_gz, name) == getattr(from_xml, name), name
    assert [o.id for o in from_gz.obstacles] == \
        [o.id for o in from_xml.obstacles]
    assert from_gz.road.equals(from_xml.road)
