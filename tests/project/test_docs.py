"""The documentation checked against the code (issue 22), pure Python, no ROS node:

- links: every relative link and image of README.md, docs/*.md, tests/README.md and
  bag_tools/README.md names an existing file, and its ``#anchor`` a heading of that file
  (GitHub's slugs); links in fenced code blocks and code spans, and URLs, are not links;
- modules: the layout block of docs/packages.md ("## Layout") lists exactly the modules of the
  packages (``__init__.py`` and ``setup.py`` aside), read from the tree at test time (git's
  tracked and untracked files, ignored ones left out), and every path it lists exists;
- options: every ``--option`` of every ``acm-sim`` and ``bag-tools`` subcommand is written in
  code (a code span or a fenced block) on docs/usage.md or on the page its table "Every
  command's options" names for that command; every ``--option`` written in code anywhere in
  the documentation exists (in the subcommand it follows, ``acm-sim run --x``, else in any),
  or is another tool's (``FOREIGN_OPTIONS``);
- pointers: every document that the string literals and comments of src/ and bag_tools/, and
  the rendered ``--help`` of both commands, name (``docs/x.md``, ``x.md#anchor``,
  ``README.md#anchor``, ``README "Section"``, ``docs/x.md, "Section"``) exists, and so does
  the section or anchor.

Each checker is a function of texts or a directory; the fixtures below show that each one
reports what it should."""

from __future__ import annotations

import argparse
import ast
import io
import re
import subprocess
import tokenize
import unicodedata
import urllib.parse
from collections.abc import Iterable, Iterator, Mapping
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
DOCS = ["README.md", "tests/README.md", "bag_tools/README.md",
        *sorted(p.relative_to(ROOT).as_posix() for p in (ROOT / "docs").glob("*.md"))]
USAGE = "docs/usage.md"
PACKAGES = "docs/packages.md"
COMMAND_TABLE = "Every command's options"  # the heading of usage.md's command -> page table
# Options written in the docs that belong to other tools' command lines, not to acm-sim or
# bag-tools.
FOREIGN_OPTIONS = {
    "--ros-args": "ros2 run / a node's command line (ROS arguments follow)",
    "--enclave": "ROS argument after --ros-args (the run's security enclave)",
    "--host": "dask scheduler",
    "--port": "dask scheduler",
    "--nthreads": "dask worker",
    "--nworkers": "dask worker",
    "--hostfile": "dask ssh",
    "--strict": "mypy --strict (make lint)",
    "--dist": "pytest-xdist's scheduling (make test)",
    "--controllers": "python -m acm_vehicle_sim.studies.standard_tests (its own argparse)",
}
# Bare *.md names in the code that are files the commands write, not documents.
OUTPUT_FILES = {"report.md": "bag-tools report, acm-sim demo / report-card",
                "summary.md": "acm-sim sweep"}


# -- Markdown -----------------------------------------------------------------------------

_FENCE = re.compile(r"^ {0,3}(`{3,}|~{3,})")
_CODE_SPAN = re.compile(r"(?<!`)(`+)(?!`)((?:(?!\n[ \t]*\n).)+?)(?<!`)\1(?!`)", re.S)
_LINK = re.compile(r"!?\[((?:[^\[\]]|\[[^\]]*\])*)\]\(\s*<?([^)\s>]*)>?(?:\s+[\"'(][^)]*)?\)")
_HEADING = re.compile(r"^ {0,3}(#{1,6})(?:[ \t]+(.*?))?(?:[ \t]+#+)?[ \t]*$")
_OPTION = re.compile(r"(?<![\w-])--[a-z][a-z0-9]*(?:-[a-z0-9]+)*")


def split_fences(text: str) -> tuple[str, list[tuple[int, str]]]:
    """(the text with every fenced code block's lines blanked, line numbers kept; the fenced
    lines, numbered from 1, fences excluded)."""
    prose, code = [], []
    fence = ""
    for number, line in enumerate(text.split("\n"), 1):
        m = _FENCE.match(line)
        if fence:
            if m and m.group(1)[0] == fence[0] and len(m.group(1)) >= len(fence) \
                    and not line[m.end():].strip():
                fence = ""
            else:
                code.append((number, line))
            prose.append("")
        elif m:
            fence = m.group(1)
            prose.append("")
        else:
            prose.append(line)
    return "\n".join(prose), code


def code_spans(prose: str) -> Iterator[tuple[int, str]]:
    """(line, content) of every inline code span of ``prose`` (one may span lines)."""
    for m in _CODE_SPAN.finditer(prose):
        yield prose.count("\n", 0, m.start()) + 1, m.group(2)


def links(text: str) -> Iterator[tuple[int, str]]:
    """(line, target) of every link and image outside code."""
    prose, _ = split_fences(text)
    prose = _CODE_SPAN.sub(lambda m: "x" * len(m.group(0).replace("\n", "")) + "\n"
                           * m.group(0).count("\n"), prose)
    for m in _LINK.finditer(prose):
        yield prose.count("\n", 0, m.start()) + 1, m.group(2)


def slug(heading: str) -> str:
    """GitHub's anchor of a heading: its rendered text lowercased, every character but
    letters, marks, digits, ``-`` and ``_`` dropped, each space a ``-``."""
    text = _LINK.sub(lambda m: m.group(1), heading).replace("`", "").replace("*", "")
    text = re.sub(r"<[^>]+>", "", text).strip().lower()
    return "".join("-" if c == " " else c for c in text
                   if c in " -_" or unicodedata.category(c)[0] in "LMN")


def anchors(text: str) -> list[str]:
    """The anchors of the headings of ``text`` in order, repeats numbered as GitHub does
    (``x``, ``x-1``, ``x-2``)."""
    prose, _ = split_fences(text)
    out: list[str] = []
    seen: set[str] = set()
    for line in prose.split("\n"):
        m = _HEADING.match(line)
        if not m:
            continue
        base = anchor = slug(m.group(2) or "")
        n = 0
        while anchor in seen:
            n += 1
            anchor = f"{base}-{n}"
        seen.add(anchor)
        out.append(anchor)
    return out


def broken_links(root: Path, files: Iterable[str]) -> list[str]:
    """Every relative link of ``files`` (paths under ``root``) to a missing file, or to a
    heading the target does not have."""
    problems = []
    for name in files:
        source = root / name
        for line, target in links(source.read_text(encoding="utf-8")):
            if not target or re.match(r"[a-zA-Z][a-zA-Z0-9+.-]*:", target):
                continue  # a URL (http:, https:, mailto:)
            path, _, anchor = target.partition("#")
            path = urllib.parse.unquote(path)
            file = (source.parent / path) if path else source
            where = f"{name}:{line}: ({target})"
            if not file.exists():
                problems.append(f"{where}: no file {path}")
            elif anchor and file.suffix == ".md" and anchor not in anchors(
                    file.read_text(encoding="utf-8")):
                problems.append(f"{where}: {path or name} has no heading #{anchor}")
    return problems


# -- Modules ------------------------------------------------------------------------------

def layout_block(text: str) -> list[str]:
    """The lines of the first fenced block under the heading ``## Layout``."""
    lines = text.split("\n")
    start = next(i for i, line in enumerate(lines) if line.strip() == "## Layout")
    opening = next(i for i in range(start, len(lines)) if _FENCE.match(lines[i]))
    closing = next(i for i in range(opening + 1, len(lines)) if _FENCE.match(lines[i]))
    return lines[opening + 1:closing]


def layout_paths(block: Iterable[str]) -> tuple[list[str], list[str]]:
    """(the paths the layout lists, folders ending in ``/``; the lines it cannot read).

    A line is a path and its description; a path at column 0 is a root (a package folder,
    ``src/pkg/pkg/``), an indented one lies in the nearest less indented folder above it
    (``standards/`` and its deeper indented modules)."""
    paths, bad = [], []
    stack: list[tuple[int, str]] = []  # (indent, folder path)
    for line in block:
        if not line.strip():
            continue
        indent = len(line) - len(line.lstrip(" "))
        token = line.split()[0]
        if not re.fullmatch(r"[\w.-]+(/[\w.-]+)*/?", token) or not (
                token.endswith("/") or "." in token):
            bad.append(line)
            continue
        while stack and stack[-1][0] >= indent:
            stack.pop()
        if indent and not stack:
            bad.append(line)
            continue
        path = (stack[-1][1] if stack else "") + token
        paths.append(path)
        if token.endswith("/"):
            stack.append((indent, path))
    return paths, bad


def tree_files(root: Path, *folders: str) -> list[str]:
    """The .py files under ``folders`` as the tree has them now: git's tracked and untracked
    files that exist, ignored ones left out (outside a git checkout: every file but caches)."""
    try:
        listing = subprocess.run(["git", "ls-files", "-z", "--cached", "--others",
                                  "--exclude-standard", "--", *folders],
                                 cwd=root, capture_output=True, text=True, check=True).stdout
        files = [f for f in listing.split("\0") if f.endswith(".py")]
    except (OSError, subprocess.CalledProcessError):
        files = [p.relative_to(root).as_posix() for d in folders for p in (root / d).rglob("*.py")
                 if "__pycache__" not in p.parts]
    return sorted({f for f in files if (root / f).is_file()})


def tree_modules(root: Path) -> set[str]:
    """The modules of the packages (src/<pkg>/<pkg>/**.py, bag_tools/bag_tools/**.py) in the
    tree now (``tree_files``), ``__init__.py`` aside."""
    out = set()
    for file in tree_files(root, "src", "bag_tools"):
        parts = file.split("/")
        package = (len(parts) >= 4 and parts[0] == "src" and parts[1] == parts[2]) or (
            len(parts) >= 3 and parts[:2] == ["bag_tools", "bag_tools"])
        if package and parts[-1] != "__init__.py":
            out.add(file)
    return out


def module_differences(root: Path, packages_md: str) -> list[str]:
    """What the layout block of ``packages_md`` lists that does not exist, the modules it
    leaves out, and the lines it cannot read."""
    paths, bad = layout_paths(layout_block(packages_md))
    listed = {p for p in paths if p.endswith(".py")}
    problems = [f"layout line not 'path  description': {line!r}" for line in bad]
    problems += [f"listed in the layout, not in the tree: {p}" for p in paths
                 if not (root / p).exists()]
    problems += [f"in the tree, not in the layout: {m}"
                 for m in sorted(tree_modules(root) - listed)]
    return problems


# -- Options ------------------------------------------------------------------------------

def subcommand_options(parser: argparse.ArgumentParser) -> dict[str, set[str]]:
    """Every subcommand of ``parser`` and its ``--options`` (``--help`` aside)."""
    choices = parser._subparsers._group_actions[0].choices  # type: ignore[union-attr]
    return {name: {s for action in sub._actions for s in action.option_strings
                   if s.startswith("--") and s != "--help"}
            for name, sub in choices.items()}


def cli_parsers() -> dict[str, argparse.ArgumentParser]:
    from acm_vehicle_sim.cli.parser import build_parser
    from bag_tools.cli import build_parser as build_bag_parser

    return {"acm-sim": build_parser(), "bag-tools": build_bag_parser()}


def cli_options() -> dict[str, set[str]]:
    """``{"acm-sim run": {"--mu", ...}, ..., "bag-tools info": {"--json"}, ...}``."""
    return {f"{tool} {sub}": options for tool, parser in cli_parsers().items()
            for sub, options in subcommand_options(parser).items()}


def code_pieces(text: str) -> Iterator[tuple[int, str]]:
    """(line, text) of the code of a page: each fenced line (``\\``-continued lines joined,
    a ``# comment`` a piece of its own) and each code span."""
    prose, code = split_fences(text)
    pending: tuple[int, str] | None = None
    for number, line in code:
        if pending is not None:
            number, line = pending[0], pending[1] + " " + line.strip()
        if line.rstrip().endswith("\\"):
            pending = (number, line.rstrip()[:-1])
            continue
        pending = None
        comment = re.search(r"(?:^|\s)#", line)
        if comment is None:
            yield number, line
        else:
            yield number, line[:comment.start()]
            yield number, line[comment.end():].replace("`", " ")
    if pending is not None:
        yield pending
    yield from code_spans(prose)


def written_options(text: str) -> Iterator[tuple[int, str | None, str]]:
    """(line, command, option) of every ``--option`` written in code: command is the
    ``acm-sim SUB`` / ``bag-tools SUB`` the option follows in its command line, or None."""
    for number, piece in code_pieces(text):
        for segment in re.split(r"&&|;", piece):
            marks = [(m.start(), f"{m.group(1)} {m.group(2)}")
                     for m in re.finditer(r"\b(acm-sim|bag-tools)\s+([a-z][a-z-]*)", segment)]
            for m in _OPTION.finditer(segment):
                before = [c for at, c in marks if at < m.start()]
                yield number, (before[-1] if before else None), m.group(0)


def undocumented_options(command: str, options: Iterable[str], doc_text: str) -> list[str]:
    """The options of ``command`` that ``doc_text`` does not write in code."""
    written = {option for _, _, option in written_options(doc_text)}
    return [f"{command} {option}" for option in sorted(set(options) - written)]


def unknown_options(name: str, doc_text: str, options: Mapping[str, set[str]]) -> list[str]:
    """The ``--options`` written in code in ``doc_text`` (page ``name``) that no command has
    (or not the one they follow), other tools' (``FOREIGN_OPTIONS``) aside."""
    every = set().union(*options.values())
    problems = []
    for line, command, option in written_options(doc_text):
        if option in FOREIGN_OPTIONS or option == "--help":
            continue
        if command in options:
            if option not in options[command]:
                problems.append(f"{name}:{line}: `{command}` has no {option}")
        elif option not in every:
            problems.append(f"{name}:{line}: no command has {option}")
    return problems


def command_pages(usage: str, commands: Iterable[str]) -> tuple[dict[str, list[str]], list[str]]:
    """The table under ``## Every command's options`` of usage.md: command -> the pages (docs/
    relative) its row links to (none: usage.md itself); and the problems: a command without a
    row, one in two rows. A cell ``bag-tools`` stands for every bag-tools subcommand."""
    lines = usage.split("\n")
    start = next(i for i, line in enumerate(lines) if line.strip() == f"## {COMMAND_TABLE}")
    rows: dict[str, list[str]] = {}
    problems = []
    commands = list(commands)
    for line in lines[start + 1:]:
        if line.startswith("#"):
            break
        if not line.startswith("|") or re.fullmatch(r"\|[\s|:-]+\|", line.strip()):
            continue
        cells = line.strip("|").split("|")
        named = re.findall(r"`((?:acm-sim|bag-tools)(?: [a-z-]+)?)`", cells[0])
        pages = sorted({t.partition("#")[0] for _, t in links("|".join(cells[1:]))} - {""})
        for name in named:
            for command in (c for c in commands
                            if c == name or (name == "bag-tools" and c.startswith(name + " "))):
                if command in rows:
                    problems.append(f"{command} has two rows")
                rows[command] = pages
    problems += [f"{c} has no row in usage.md's table" for c in commands if c not in rows]
    return rows, problems


# -- Pointers from the code ---------------------------------------------------------------

_DOC_FILE = re.compile(r"(?<![\w/.-])((?:[\w.-]+/)*[\w.-]+\.md)(?:#([\w-]+))?"
                       r"(?:,? [\"'“]([^\"'”]+)[\"'”])?")
_README_SECTION = re.compile(r"\bREADME(?!\.md)(?:'s)?,? (?:section )?[\"'“]([^\"'”]+)[\"'”]")


def code_texts(path: Path) -> Iterator[tuple[int, str]]:
    """(line, text) of every string literal (implicitly joined parts as one) and every run of
    comment lines of a Python file."""
    source = path.read_text(encoding="utf-8")
    tree = ast.parse(source)
    parts = {id(inner) for node in ast.walk(tree) if isinstance(node, ast.JoinedStr)
             for inner in ast.walk(node) if inner is not node}  # an f-string's: read whole
    for node in ast.walk(tree):
        if id(node) in parts:
            continue
        if isinstance(node, ast.Constant) and isinstance(node.value, str):
            yield node.lineno, node.value
        elif isinstance(node, ast.JoinedStr):
            yield node.lineno, "".join(v.value if isinstance(v, ast.Constant) else "{}"
                                       for v in node.values)
    run: list[str] = []
    first = 0
    last = -1
    for token in tokenize.generate_tokens(io.StringIO(source).readline):
        if token.type == tokenize.COMMENT:
            if token.start[0] != last + 1 and run:
                yield first, " ".join(run)
                run = []
            if not run:
                first = token.start[0]
            run.append(token.string.lstrip("#").strip())
            last = token.start[0]
    if run:
        yield first, " ".join(run)


def stale_pointers(texts: Iterable[tuple[str, str]], root: Path) -> list[str]:
    """Every document, anchor or section that ``texts`` ((origin, text) pairs) name and ``root``
    does not have: ``docs/x.md``, ``x.md#anchor`` (a bare name: README.md, or a page of
    docs/), ``README.md#anchor``, ``README "Section"``, ``docs/x.md, "Section"``."""
    problems = []
    cache: dict[Path, list[str]] = {}

    def heads(file: Path) -> list[str]:
        if file not in cache:
            cache[file] = anchors(file.read_text(encoding="utf-8"))
        return cache[file]

    for origin, raw in texts:
        text = " ".join(raw.split())
        for m in _DOC_FILE.finditer(text):
            name, anchor, section = m.groups()
            if name in OUTPUT_FILES and not anchor and not section:
                continue
            file = root / name if "/" in name or name == "README.md" else root / "docs" / name
            if not file.is_file():
                problems.append(f"{origin}: {m.group(0)}: no document {name}")
            elif anchor and anchor not in heads(file):
                problems.append(f"{origin}: {m.group(0)}: {name} has no heading #{anchor}")
            elif section and slug(section) not in heads(file):
                problems.append(f"{origin}: {m.group(0)}: {name} has no section {section!r}")
        for m in _README_SECTION.finditer(text):
            if slug(m.group(1)) not in heads(root / "README.md"):
                problems.append(f"{origin}: {m.group(0)}: README.md has no section "
                                f"{m.group(1)!r}")
    return problems


def source_texts(root: Path) -> list[tuple[str, str]]:
    """("path:line", text) of the string literals and comments of every .py file under src/
    and bag_tools/ (``tree_files``)."""
    return [(f"{file}:{line}", text) for file in tree_files(root, "src", "bag_tools")
            for line, text in code_texts(root / file)]


def help_texts(monkeypatch: pytest.MonkeyPatch) -> list[tuple[str, str]]:
    """("acm-sim run --help", text), ...: the rendered help of both commands and of every
    subcommand, unwrapped (wide columns: no line break inside an anchor)."""
    monkeypatch.setenv("COLUMNS", "10000")
    out = []
    for tool, parser in cli_parsers().items():
        out.append((f"{tool} --help", parser.format_help()))
        choices = parser._subparsers._group_actions[0].choices  # type: ignore[union-attr]
        out += [(f"{tool} {sub} --help", p.format_help()) for sub, p in choices.items()]
    return out


# -- Fixtures: each check reports what it should ------------------------------------------

def test_slugs_follow_github() -> None:
    text = "\n".join(["# Yaw control (thesis chapters 5.8 and 7)", "## H∞ (`hinf`)",
                      "## FMVSS 126 S7.6 — slowly increasing steer, A",
                      "## Side-wind (`side_wind`)", "## Größe Ψ̇", "## Notes", "```",
                      "# not a heading", "```", "## Notes", "## Notes",
                      "### [Linked](x.md) *words*"])
    assert anchors(text) == ["yaw-control-thesis-chapters-58-and-7", "h-hinf",
                             "fmvss-126-s76--slowly-increasing-steer-a", "side-wind-side_wind",
                             "größe-ψ̇", "notes", "notes-1", "notes-2", "linked-words"]


def test_a_broken_link_and_a_bad_anchor_are_reported(tmp_path: Path) -> None:
    (tmp_path / "docs").mkdir()
    (tmp_path / "docs" / "b.md").write_text("# B\n\n## Real heading\n\n## Real heading\n")
    (tmp_path / "a.md").write_text(
        "# A\n\nSee [b](docs/b.md#real-heading), [again](docs/b.md#real-heading-1),\n"
        "[gone](docs/missing.md), [bad anchor](docs/b.md#no-such-heading), [self](#a),\n"
        "[web](https://example.org/x.md), `[code](nowhere.md)`, ![img](docs/none.png).\n\n"
        "```\n[in a fence](nowhere.md)\n```\n")
    problems = broken_links(tmp_path, ["a.md", "docs/b.md"])
    assert len(problems) == 3, problems
    assert "a.md:4: (docs/missing.md)" in problems[0]
    assert "no heading #no-such-heading" in problems[1]
    assert "a.md:5: (docs/none.png)" in problems[2]


def test_a_stale_pointer_is_reported(tmp_path: Path) -> None:
    (tmp_path / "docs").mkdir()
    (tmp_path / "README.md").write_text("# Title\n\n## Commands\n")
    (tmp_path / "docs" / "usage.md").write_text("# Usage\n\n## Options and their ranges\n")
    module = tmp_path / "mod.py"
    module.write_text(
        '# Ranges: README "Options and their\n'
        '# ranges" (moved).\n'
        'HELP = ("see README \'Commands\' and docs/usage.md#options-and-their-ranges; "\n'
        '        "docs/usage.md, \\"No such section\\"")\n'
        'ERROR = f"{1}: docs/gone.md, usage.md#nope; report.md is an output"\n')
    texts = [(f"mod.py:{line}", text) for line, text in code_texts(module)]
    problems = stale_pointers(texts, tmp_path)
    assert len(problems) == 4, problems
    assert any("README.md has no section 'Options and their ranges'" in p for p in problems)
    assert any("no section 'No such section'" in p for p in problems)
    assert any("no document docs/gone.md" in p for p in problems)
    assert any("usage.md has no heading #nope" in p for p in problems)


def test_an_undocumented_and_an_unknown_option_are_reported() -> None:
    parser = argparse.ArgumentParser(prog="tool")
    sub = parser.add_subparsers(dest="command")
    go = sub.add_parser("go")
    go.add_argument("--alpha")
    go.add_argument("--beta-rate")
    sub.add_parser("stop").add_argument("--json", action="store_true")
    options = {f"acm-sim {k}": v for k, v in subcommand_options(parser).items()}
    doc = ("# Tool\n\n`acm-sim go --alpha 1` and `--json`; --beta-rate is in prose only.\n\n"
           "```sh\nacm-sim stop --json --alpha 2   # --beta-rate in a comment is generic\n"
           "acm-sim go \\\n    --gamma 3\ndask worker --nthreads 1\n```\n")
    assert undocumented_options("acm-sim go", options["acm-sim go"], doc) == []
    assert undocumented_options("acm-sim go", options["acm-sim go"],
                                doc.replace("--beta-rate in", "in")) == ["acm-sim go --beta-rate"]
    assert unknown_options("doc.md", doc, options) == [
        "doc.md:6: `acm-sim stop` has no --alpha", "doc.md:7: `acm-sim go` has no --gamma"]


def test_a_layout_that_misses_or_invents_a_module_is_reported(tmp_path: Path) -> None:
    for file in ("src/pkg/pkg/__init__.py", "src/pkg/pkg/a.py", "src/pkg/pkg/sub/b.py",
                 "src/pkg/pkg/sub/c.py", "src/pkg/setup.py", "src/pkg/test/t.py"):
        (tmp_path / file).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / file).write_text("")
    doc = ("# P\n\n## Layout\n\n```\nsrc/pkg/pkg/   the package\n  a.py   one\n"
           "  sub/   a folder:\n    b.py   two\n  gone.py   removed\n  just words\n```\n")
    assert module_differences(tmp_path, doc) == [
        "layout line not 'path  description': '  just words'",
        "listed in the layout, not in the tree: src/pkg/pkg/gone.py",
        "in the tree, not in the layout: src/pkg/pkg/sub/c.py"]


# -- The real tree ------------------------------------------------------------------------

def test_every_link_and_anchor_resolves() -> None:
    assert broken_links(ROOT, DOCS) == []


def test_the_layout_lists_every_module_and_only_those() -> None:
    assert module_differences(ROOT, (ROOT / PACKAGES).read_text(encoding="utf-8")) == []


def test_usage_names_the_page_of_every_command() -> None:
    _, problems = command_pages((ROOT / USAGE).read_text(encoding="utf-8"), cli_options())
    assert problems == []


def test_every_option_is_documented() -> None:
    usage = (ROOT / USAGE).read_text(encoding="utf-8")
    options = cli_options()
    pages, _ = command_pages(usage, options)
    problems = []
    for command, opts in options.items():
        text = "\n\n".join([usage, *((ROOT / "docs" / p).read_text(encoding="utf-8")
                                     for p in pages.get(command, []))])
        problems += undocumented_options(command, opts, text)
    assert problems == []


def test_every_documented_option_exists() -> None:
    options = cli_options()
    problems = [p for name in DOCS
                for p in unknown_options(name, (ROOT / name).read_text(encoding="utf-8"),
                                         options)]
    assert problems == []


def test_every_pointer_from_the_code_and_the_help_resolves(
        monkeypatch: pytest.MonkeyPatch) -> None:
    assert stale_pointers([*source_texts(ROOT), *help_texts(monkeypatch)], ROOT) == []
