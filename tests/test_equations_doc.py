"""docs/equations.md maps each implemented thesis equation to a function and a test that exist."""

from __future__ import annotations

import importlib
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
REQUIRED = ["6.1", "6.2", "6.3", "6.4", "6.5", "6.8", *(f"6.{n}" for n in range(17, 24))]
ROW = re.compile(r"^\| \((6\.\d+)\) \| .* \| `([\w.]+)` \| `(tests/[\w/]+\.py)::(\w+)` \|$")


def _rows() -> list[tuple[str, str, str, str]]:
    text = (ROOT / "docs" / "equations.md").read_text()
    return [m.groups() for line in text.splitlines() if (m := ROW.match(line))]


def _resolve(dotted: str) -> tuple[object, Path]:
    parts = dotted.split(".")
    for i in range(len(parts), 0, -1):
        try:
            module = importlib.import_module(".".join(parts[:i]))
        except ModuleNotFoundError:
            continue
        obj: object = module
        for name in parts[i:]:
            obj = getattr(obj, name)  # AttributeError: renamed or lost
        assert module.__file__ is not None
        return obj, Path(module.__file__)
    raise AssertionError(f"{dotted}: no such module")


def test_every_implemented_equation_has_a_row() -> None:
    assert sorted({eq for eq, *_ in _rows()}, key=lambda e: int(e.split(".")[1])) == REQUIRED


def test_every_listed_function_exists_and_its_module_cites_the_equation() -> None:
    for eq, dotted, _, _ in _rows():
        obj, path = _resolve(dotted)
        assert callable(obj), dotted
        assert f"({eq})" in path.read_text(), f"{path.name} does not cite ({eq})"


def test_every_listed_test_exists() -> None:
    for eq, _, test_file, test_name in _rows():
        source = (ROOT / test_file).read_text()
        assert re.search(rf"^def {test_name}\(", source, re.M), f"({eq}): {test_file}::{test_name}"


def test_the_code_cites_the_specification_in_docs_which_has_every_cited_section() -> None:
    spec = (ROOT / "docs" / "spec.md").read_text()
    sections = set(re.findall(r"^#+ (\d+(?:\.\d+)?)\.? ", spec, re.M))
    sources = [*(ROOT / "src" / "loadshare").rglob("*.py"), *(ROOT / "src" / "loadshare").rglob("*.yaml"),
               *(ROOT / "docs").glob("*.md"), ROOT / "README.md"]
    for path in sources:
        text = path.read_text()
        assert "SPEC §" not in text, f"{path.name} cites SPEC §: cite docs/spec.md §"
        for section in re.findall(r"docs/spec\.md §(\d+(?:\.\d+)?)", text):
            assert section.rstrip(".") in sections, f"{path.name}: docs/spec.md §{section}"
