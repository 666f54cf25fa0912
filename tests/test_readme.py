"""Every README snippet runs as copied, and every relative link in the README exists.

Every fenced block tagged ``bash``, ``sh``, ``shell`` or ``python`` in ``README.md`` is one test
case: a shell block runs in ``bash -e`` (``set -o pipefail`` too), a Python block as a script
(``python snippet.py``), each in a fresh temporary folder that holds a copy of the repository's
tracked files (the package aside: snippets import the installed one), so that
``tests/data/icrcpp/sphere.obj`` and the like resolve as they do in a checkout, while whatever a
snippet writes stays in the temporary folder. The virtual environment's ``bin`` (``icr-opt``,
``python``) comes first on ``PATH``.

A block that must not run here (the set-up command, the whole test suite) carries the marker
line ``<!-- readme-test: skip -->`` right above its opening fence, optionally with a reason
(``<!-- readme-test: skip (the set-up command) -->``); an HTML comment, so the rendered README
does not show it. Blocks in other languages (``bibtex``, ``text``, untagged) are never run.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
README = ROOT / "README.md"

#: The marker line that keeps the next fenced block from running.
SKIP_MARKER = re.compile(r"^\s*<!--\s*readme-test:\s*skip\b.*-->\s*$")
RUN_LANGUAGES = {"bash": "shell", "sh": "shell", "shell": "shell", "python": "python"}
#: Top-level folders not copied into a snippet's folder (the installed package).
PACKAGES = {"icr_opt"}
#: Seconds a block may take before it counts as failed.
BLOCK_TIMEOUT_S = 600


@dataclass(frozen=True)
class Block:
    """A fenced code block: its language tag, its text, its first line (1-based), skipped?"""

    language: str
    code: str
    line: int
    skip: bool


def fenced_blocks(text: str) -> list[Block]:
    """Every fenced block (```` ``` ```` or ``~~~``, any language) of a markdown text, in order."""
    blocks: list[Block] = []
    lines = text.splitlines()
    i = 0
    while i < len(lines):
        m = re.match(r"^(\s*)(`{3,}|~{3,})\s*([\w+-]*)", lines[i])
        if not m:
            i += 1
            continue
        fence, language = m.group(2), m.group(3).lower()
        j = i - 1
        while j >= 0 and not lines[j].strip():
            j -= 1
        skip = j >= 0 and bool(SKIP_MARKER.match(lines[j]))
        body: list[str] = []
        k = i + 1
        while k < len(lines) and not lines[k].strip().startswith(fence):
            body.append(lines[k])
            k += 1
        blocks.append(Block(language, "\n".join(body) + "\n", i + 1, skip))
        i = k + 1
    return blocks


def runnable_blocks() -> list[Block]:
    return [
        b for b in fenced_blocks(README.read_text(encoding="utf-8")) if b.language in RUN_LANGUAGES
    ]


def _checkout_copy(tmp: Path) -> None:
    """A copy of the repository's tracked files (``git ls-files``; without git, its top-level
    entries but the hidden ones), less the package itself: a snippet must import the installed
    ``icr_opt`` (whose compiled kernels are cached), not a copy beside it."""
    try:
        listed = subprocess.run(
            ["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, check=True, timeout=60
        ).stdout.decode()
        files = [f for f in listed.split("\0") if f]
    except (OSError, subprocess.SubprocessError):
        files = [
            str(p.relative_to(ROOT))
            for p in ROOT.rglob("*")
            if p.is_file() and not any(part.startswith(".") for part in p.relative_to(ROOT).parts)
        ]
    for name in files:
        if name.split("/", 1)[0] in PACKAGES or not (ROOT / name).is_file():
            continue
        (tmp / name).parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(ROOT / name, tmp / name)


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["PATH"] = os.pathsep.join([os.path.dirname(sys.executable), env.get("PATH", "")])
    env.setdefault("MPLBACKEND", "Agg")
    env.pop("ICR_OPT_DEBUG", None)
    return env


def test_parser_finds_blocks_and_markers() -> None:
    text = (
        "intro\n\n```bash\necho hi\n```\n\n<!-- readme-test: skip (set-up) -->\n"
        "```python\nraise SystemExit(1)\n```\n\n~~~sh\nls\n~~~\n```bibtex\n@x{}\n```\n"
    )
    blocks = fenced_blocks(text)
    assert [(b.language, b.line, b.skip) for b in blocks] == [
        ("bash", 3, False),
        ("python", 8, True),
        ("sh", 12, False),
        ("bibtex", 15, False),
    ]
    assert blocks[0].code == "echo hi\n"


def test_readme_has_shell_and_python_blocks_to_run() -> None:
    blocks = runnable_blocks()
    ran = [b for b in blocks if not b.skip]
    assert {RUN_LANGUAGES[b.language] for b in ran} == {"shell", "python"}


@pytest.mark.parametrize(
    "block", runnable_blocks(), ids=lambda b: f"README.md:{b.line}-{b.language}"
)
def test_readme_block_runs(block: Block, tmp_path: Path) -> None:
    if block.skip:
        pytest.skip("marked <!-- readme-test: skip --> in the README")
    _checkout_copy(tmp_path)
    if RUN_LANGUAGES[block.language] == "shell":
        script = tmp_path / "snippet.sh"
        script.write_text("set -e -o pipefail\n" + block.code)
        cmd = ["bash", str(script)]
    else:
        script = tmp_path / "snippet.py"
        script.write_text(block.code)
        cmd = [sys.executable, str(script)]
    proc = subprocess.run(
        cmd, cwd=tmp_path, env=_env(), capture_output=True, text=True, timeout=BLOCK_TIMEOUT_S
    )
    assert proc.returncode == 0, (
        f"README.md line {block.line} ({block.language}) exited {proc.returncode}\n"
        f"--- stdout\n{proc.stdout[-3000:]}\n--- stderr\n{proc.stderr[-3000:]}"
    )
    assert "Traceback" not in proc.stderr, proc.stderr[-3000:]


def test_readme_links_exist() -> None:
    """Every relative link and image of the README names a file or folder of the repository."""
    text = README.read_text(encoding="utf-8")
    text = "\n".join(b for i, b in enumerate(re.split(r"^```.*$", text, flags=re.M)) if i % 2 == 0)
    missing = []
    for target in re.findall(r"\]\(([^)\s]+)\)", text):
        if re.match(r"^[a-z]+:", target) or target.startswith("#"):
            continue
        path = target.split("#", 1)[0]
        if path and not (ROOT / path).exists():
            missing.append(target)
    assert not missing, missing
