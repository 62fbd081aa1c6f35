"""The keys docs/outputs.md documents for a JSON output file, compared with a real file's.

A file's section in docs/outputs.md (a heading ending in its name, e.g. `## calibration.json
keys`) lists its keys as bullets: `` - `key`, `other_key`: meaning (unit) ``. A key is a
dotted path into nested objects; `[]` stands for every element of a list of objects; an
upper-case segment of PLACEHOLDERS stands for a variable key (`parameters.NAME`). A bullet
whose keys are followed by `(when ...)` documents keys a run need not write.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

DOC = Path(__file__).resolve().parent.parent / "docs" / "outputs.md"

# Variable keys: a calibration parameter's or a config key's name, a normal stress.
NAME_PATTERN = r"[A-Za-z_][A-Za-z_0-9]*"
PLACEHOLDERS = {"NAME": NAME_PATTERN, "KEY": NAME_PATTERN, "SIGMA": r"[0-9][0-9.e+]*"}
BULLET = re.compile(r"^- ((?:`[^`]+`(?:, )?)+)( \(when [^)]*\))?:")


@dataclass(frozen=True)
class DocumentedKey:
    path: str
    conditional: bool  # a run need not write it

    def pattern(self) -> re.Pattern:
        parts = re.split(r"(\.|\[\])", self.path)
        return re.compile("".join(PLACEHOLDERS.get(part) or re.escape(part) for part in parts))

    def matches(self, key: str) -> bool:
        return self.pattern().fullmatch(key) is not None


def documented(name: str, text: str | None = None) -> list[DocumentedKey]:
    """The keys the section of docs/outputs.md for the file `name` lists."""
    lines = (DOC.read_text() if text is None else text).splitlines()
    heading = next((i for i, line in enumerate(lines)
                    if line.startswith("#") and f"`{name}`" in line), None)
    if heading is None:
        raise AssertionError(f"docs/outputs.md has no section for {name}")
    bullets: list[str] = []
    for line in lines[heading + 1:]:
        if line.startswith("#"):
            break
        if line.startswith("- "):
            bullets.append(line)
        elif line.startswith("  ") and bullets:
            bullets[-1] += " " + line.strip()
    keys = []
    for bullet in bullets:
        found = BULLET.match(bullet)
        if found:
            keys += [DocumentedKey(path, bool(found.group(2)))
                     for path in re.findall(r"`([^`]+)`", found.group(1))]
    return keys


def leaves(value, prefix: str = "") -> dict[str, object]:
    """Each dotted path to a value that is not an object or a list of objects, with the
    value (of one list element); an empty object or list is a leaf too."""
    if isinstance(value, dict) and value:
        items = value.items()
    elif isinstance(value, list) and value and all(isinstance(v, dict) for v in value):
        items = [("[]", element) for element in value]
    else:
        return {prefix: value}
    found: dict[str, object] = {}
    for key, element in items:
        found |= leaves(element, prefix + key if key == "[]" or not prefix else f"{prefix}.{key}")
    return found


def compare(data: dict, keys: list[DocumentedKey]) -> tuple[list[str], list[str]]:
    """(keys of `data` no documented key names, documented keys `data` lacks).

    An empty object or list in `data` covers the documented keys inside it: their elements
    are documented, only this run had none.
    """
    found = leaves(data)
    named = {key for key in found if any(k.matches(key) for k in keys)}
    empty = {key for key in set(found) - named
             if found[key] in ({}, []) and any(_inside(k, key) for k in keys)}
    missing = [k.path for k in keys if not k.conditional
               and not any(k.matches(key) for key in named)
               and not any(_inside(k, key) for key in empty)]
    return sorted(set(found) - named - empty), sorted(missing)


def _inside(key: DocumentedKey, ancestor: str) -> bool:
    """Whether the documented `key` lies inside the object or list `ancestor` of a run."""
    cuts = [match.start() for match in re.finditer(r"\.|\[\]", key.path)]
    return any(DocumentedKey(key.path[:cut], False).matches(ancestor) for cut in cuts)


def assert_documented(data: dict, name: str) -> None:
    """Every key of `data` (the file `name` of a run) is documented, and every documented
    key but a conditional one is in `data`."""
    undocumented, missing = compare(data, documented(name))
    assert not undocumented, f"keys of {name} that docs/outputs.md does not name: {undocumented}"
    assert not missing, f"keys docs/outputs.md names that {name} lacks: {missing}"


def named_words() -> set[str]:
    """Every `word` docs/outputs.md writes in backticks: the keys its prose names (of
    result.json and failure_line.json, which it documents as prose)."""
    return set(re.findall(r"`([A-Za-z_0-9.]+)`", DOC.read_text()))
