"""Every mutant of ``tests/mutants.py`` still applies: its snippet stands exactly once in its
file and the tests it names exist. A refactor that moves the code a mutant targets makes the
mutation check silently skip it otherwise (a mutant that changes nothing is never killed, and
one whose snippet stands twice mutates only the first)."""

from __future__ import annotations

import re

import pytest

from . import mutants

ROOT = mutants.ROOT


@pytest.mark.parametrize("mutant", mutants.MUTANTS, ids=lambda m: m.name)
def test_the_mutant_applies_once_and_names_existing_tests(mutant):
    path = ROOT / mutant.path
    assert path.is_file(), f"{mutant.name}: {mutant.path} does not exist"
    count = path.read_text().count(mutant.old)
    assert count == 1, f"{mutant.name}: its snippet stands {count} times in {mutant.path}"
    for test in mutant.tests:
        file, _, rest = test.partition("::")
        assert (ROOT / file).is_file(), f"{mutant.name}: {file} does not exist"
        if rest:
            function = re.split(r"[\[:]", rest)[0]
            assert re.search(rf"^\s*def {function}\(", (ROOT / file).read_text(), re.M), (
                f"{mutant.name}: no test {function} in {file}")


def test_mutant_names_are_unique():
    names = [m.name for m in mutants.MUTANTS]
    assert len(names) == len(set(names))


def test_the_mutation_table_lists_every_mutant():
    """tests/README.md's table is where a reader finds what each test catches."""
    listed = set()
    for cell in re.findall(r"^\| (M[\d, M-]+) \|", (ROOT / "tests" / "README.md").read_text(),
                           re.M):
        for part in cell.split(","):
            first, _, last = part.strip().partition("-")
            listed.update(f"M{i}" for i in range(int(first[1:]), int((last or first)[1:]) + 1))
    assert listed == {m.name for m in mutants.MUTANTS}
