"""The documentation: the generated parameters page is current, every relative link in the
README and docs/ resolves, and the architecture's layout map names every module there is."""

from __future__ import annotations

import difflib
import importlib.util
import re
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.core

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)\)")
FENCE = re.compile(r"^```.*?^```", re.MULTILINE | re.DOTALL)
CODE_SPAN = re.compile(r"`[^`\n]*`")


def params_doc():
    """scripts/params_doc.py as a module (scripts/ is not a package)."""
    spec = importlib.util.spec_from_file_location("params_doc", ROOT / "scripts" / "params_doc.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # its dataclass looks its module up there
    spec.loader.exec_module(module)
    return module


def test_the_parameters_page_is_what_the_script_writes():
    script = params_doc()
    written = script.PAGE.read_text()
    expected = script.render()
    diff = "\n".join(
        difflib.unified_diff(
            written.splitlines(),
            expected.splitlines(),
            "docs/parameters.md",
            "expected",
            n=0,
            lineterm="",
        )
    )
    assert written == expected, f"docs/parameters.md is stale: run `make docs`\n{diff[:3000]}"


def slug(heading: str) -> str:
    """GitHub's anchor of a Markdown heading."""
    return re.sub(r"[^\w\- ]", "", heading.strip().lower()).replace(" ", "-")


def anchors(page: Path) -> set[str]:
    text = FENCE.sub("", page.read_text())
    return {slug(line.lstrip("#")) for line in text.splitlines() if line.startswith("#")}


def links(page: Path) -> list[str]:
    """The link targets of ``page``, outside code."""
    text = CODE_SPAN.sub("", FENCE.sub("", page.read_text()))
    return LINK.findall(text)


def test_every_relative_link_points_to_an_existing_file_and_heading():
    broken = []
    for page in PAGES:
        for target in links(page):
            if re.match(r"[a-z]+:", target):  # https:, mailto:
                continue
            path, _, anchor = target.partition("#")
            resolved = (page.parent / path).resolve() if path else page
            if not resolved.exists():
                broken.append(f"{page.relative_to(ROOT)}: {target} (no such file)")
            elif anchor and resolved.suffix == ".md" and anchor not in anchors(resolved):
                broken.append(f"{page.relative_to(ROOT)}: {target} (no such heading)")
    assert not broken, "broken links:\n" + "\n".join(broken)


def mapped_modules(page: Path) -> set[str]:
    """The modules the first code block under '## Layout' names: a line at column 0 that ends
    in '/' opens a folder, an indented line starting with a file name names one in it."""
    layout = page.read_text().split("\n## Layout\n", 1)[1]
    block = FENCE.search(layout).group(0).splitlines()[1:-1]
    folder, modules = "", set()
    for line in block:
        name = line.split()[0] if line.strip() else ""
        if not line.startswith(" ") and name.endswith("/"):
            folder = name
        elif name.endswith(".py"):
            modules.add(name if not line.startswith(" ") else folder + name)
    return modules


def test_the_layout_map_names_every_module_and_only_those():
    mapped = mapped_modules(ROOT / "docs" / "architecture.md")
    present = {
        str(path.relative_to(ROOT))
        for path in (ROOT / "scara_ros").rglob("*.py")
        if path.name != "__init__.py"
    }
    assert mapped == present, (
        "docs/architecture.md's layout map is out of date:"
        f" not in the map {sorted(present - mapped)}, no such module {sorted(mapped - present)}"
    )
