"""Config files a test or a benchmark derives from a shipped one: write_toml."""

from __future__ import annotations

from pathlib import Path


def write_toml(path: Path, data: dict) -> Path:
    """A minimal TOML writer: nested tables of numbers, strings, booleans and lists."""
    lines: list[str] = []
    _write_table(lines, "", data)
    path.write_text("\n".join(lines) + "\n")
    return path


def _write_table(lines: list[str], name: str, table: dict) -> None:
    if name:
        lines.append(f"[{name}]")
    for key, value in table.items():
        if not isinstance(value, dict):
            lines.append(f"{key} = {_toml_value(value)}")
    for key, value in table.items():
        if isinstance(value, dict):
            _write_table(lines, f"{name}.{key}" if name else key, value)


def _toml_value(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    return repr(value)
