"""Docs that cannot drift: every snippet of the README and of the docs pages runs, and prints what
the page quotes.

A fenced ``python`` or ``bash`` block is a snippet. The HTML comment on the line before it says how
to run it (``docs/development.md`` has the table): nothing (run it), ``slow`` (run it in the slow
tests), ``replace "A" "B"`` (run it with ``A`` replaced by ``B``), ``parse-only (reason)`` (parse
each command with its own argument parser instead of running it), ``setup`` (one of the README's
two set-up commands, which CI runs). A ``text`` block marked ``prints`` after a snippet is what it
prints, line for line. Each snippet runs in a temporary folder holding copies of the repository's
inputs, so that nothing it writes lands in the repository.
"""

from __future__ import annotations

import importlib
import importlib.util
import os
import re
import shlex
import shutil
import subprocess
import sys
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOC_FILES = [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]
README_LINES = 250

BLOCK = re.compile(
    r"^(?:<!-- snippet: (?P<spec>[^\n]*?) -->\n)?```(?P<lang>\w+)\n(?P<code>.*?)^```$", re.M | re.S
)
LANGUAGES = ("python", "bash")
#: Programs a ``parse-only`` block may call that are not this project's (they are not run).
EXTERNAL = ("ray", "tensorboard")
CONSOLE_SCRIPTS: dict[str, str] = {
    name: target.split(":")[0]
    for name, target in tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["scripts"].items()
}
#: What a snippet's folder gets from the repository: copied (written to by snippets) or linked.
COPIED = ("train/configs", "benchmarks/results", "agents/pretrained")
LINKED = ("tests", "docs", "examples", "mkdocs.yml", "pyproject.toml")


@dataclass
class Snippet:
    """One fenced block of a page and how to run it."""

    path: Path
    line: int
    lang: str
    code: str
    slow: bool = False
    setup: bool = False
    parse_only: str | None = None
    replacements: list[tuple[str, str]] = field(default_factory=list)
    expected: list[str] | None = None

    @property
    def name(self) -> str:
        """``page:line``."""
        return f"{self.path.relative_to(ROOT)}:{self.line}"

    def runnable(self) -> str:
        """The code as the test runs it, with the replacements made."""
        code = self.code
        for old, new in self.replacements:
            assert old in code, f"{self.name}: replace {old!r}: not in the snippet"
            code = code.replace(old, new)
        return code


def parse_spec(snippet: Snippet, spec: str) -> None:
    """Read the directives of a ``<!-- snippet: ... -->`` comment into ``snippet``."""
    for directive in (d.strip() for d in spec.split(";")):
        if directive == "slow":
            snippet.slow = True
        elif directive == "setup":
            snippet.setup = True
        elif directive.startswith("parse-only"):
            reason = re.fullmatch(r"parse-only \((.+)\)", directive)
            assert reason, f"{snippet.name}: parse-only needs a reason in brackets: {directive!r}"
            snippet.parse_only = reason.group(1)
        elif directive.startswith("replace "):
            words = shlex.split(directive)
            assert len(words) == 3, f"{snippet.name}: replace takes two quoted strings: {directive!r}"
            snippet.replacements.append((words[1], words[2]))
        else:
            raise AssertionError(f"{snippet.name}: unknown snippet directive {directive!r}")


def collect(path: Path) -> list[Snippet]:
    """The snippets of a page, each with the output it is quoted to print."""
    text = path.read_text()
    snippets: list[Snippet] = []
    for match in BLOCK.finditer(text):
        line = text.count("\n", 0, match.start("lang")) + 1
        spec, lang, code = match.group("spec"), match.group("lang"), match.group("code")
        if lang in LANGUAGES:
            snippet = Snippet(path, line, lang, code)
            if spec is not None:
                parse_spec(snippet, spec)
            snippets.append(snippet)
        elif spec is not None:
            assert spec == "prints" and lang == "text", f"{path}:{line}: {spec!r} before a {lang} block"
            assert snippets, f"{path}:{line}: a printed output before any snippet"
            previous = snippets[-1]
            assert previous.expected is None, f"{path}:{line}: a second output of {previous.name}"
            assert not (previous.setup or previous.parse_only), f"{path}:{line}: output of a snippet not run"
            previous.expected = code.rstrip("\n").split("\n")
    return snippets


SNIPPETS = [snippet for path in DOC_FILES for snippet in collect(path)]
RUN = [s for s in SNIPPETS if not s.setup and s.parse_only is None]
PARSE_ONLY = [s for s in SNIPPETS if s.parse_only is not None]


def readme_setup_commands() -> list[str]:
    return [s.code for s in SNIPPETS if s.path.name == "README.md" and s.lang == "bash"][:2]


# The pages themselves -----------------------------------------------------------------------------


def test_the_readme_is_short_and_starts_with_the_two_setup_commands() -> None:
    lines = (ROOT / "README.md").read_text().splitlines()
    assert len(lines) <= README_LINES, f"README.md has {len(lines)} lines, at most {README_LINES}"
    readme = [s for s in SNIPPETS if s.path.name == "README.md" and s.lang == "bash"]
    assert len(readme) >= 2 and all(s.setup for s in readme[:2]), "the README's first two bash blocks"
    main, tests = readme_setup_commands()
    assert "mecanum-paper" in main and "mecanum-eval" in main
    assert tests.strip().endswith("pytest -q")


def test_setup_snippets_are_the_readme_commands() -> None:
    commands = readme_setup_commands()
    setup = [s for s in SNIPPETS if s.setup]
    assert len(setup) >= 2
    for snippet in setup:
        assert snippet.code in commands, f"{snippet.name} is marked setup but is not a README command"


def test_the_docs_have_snippets_of_every_kind() -> None:
    assert len(RUN) >= 30 and PARSE_ONLY
    assert sum(s.expected is not None for s in RUN) >= 15
    assert {s.lang for s in RUN} == set(LANGUAGES)


def _table_column(path: Path, header: str) -> list[str]:
    """The first column of the Markdown table whose header row starts with ``header``."""
    lines = path.read_text().splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith(f"| {header} |"))
    rows = []
    for line in lines[start + 2 :]:
        if not line.startswith("|"):
            break
        rows.append(line.split("|")[1].strip())
    return rows


def test_the_readme_lists_every_preset_and_every_command() -> None:
    from mecanum_gym.scenario.presets import PRESETS

    presets = [re.match(r"`(\w+)`", cell).group(1) for cell in _table_column(ROOT / "README.md", "preset")]  # type: ignore[union-attr]
    assert presets == list(PRESETS)
    commands = [cell.strip("`") for cell in _table_column(ROOT / "README.md", "command")]
    assert commands == [command for command, _ in hooks().COMMANDS]


def test_every_page_is_in_the_navigation() -> None:
    import yaml

    config = yaml.safe_load((ROOT / "mkdocs.yml").read_text().replace("!!python", "python"))

    def pages(node: Any) -> list[str]:
        if isinstance(node, str):
            return [node]
        if isinstance(node, list):
            return [p for item in node for p in pages(item)]
        return [p for value in node.values() for p in pages(value)]

    listed = set(pages(config["nav"]))
    on_disk = {p.relative_to(ROOT / "docs").as_posix() for p in (ROOT / "docs").rglob("*.md")}
    assert listed == on_disk
    assert len(on_disk) >= 12


def hooks() -> Any:
    """The docs' generator module (``docs/hooks.py``)."""
    spec = importlib.util.spec_from_file_location("docs_hooks", ROOT / "docs" / "hooks.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_every_marker_of_the_pages_is_generated() -> None:
    generator = hooks()
    for path in DOC_FILES:
        text = path.read_text()
        for line in text.splitlines():
            if line.startswith("<!-- generated:"):
                assert generator.MARKER.fullmatch(line), f"{path}: malformed marker {line}"
        rendered = generator.render(text)
        assert not re.search(r"^<!-- generated:", rendered, re.M), path


def test_an_unknown_marker_fails_the_build() -> None:
    with pytest.raises(ValueError, match="unknown generated content"):
        hooks().render("<!-- generated: nonsense -->")


# Running the snippets -----------------------------------------------------------------------------


@pytest.fixture(scope="module")
def repository_untouched() -> Any:
    """Fail if the snippets changed a file of the repository (they must write into their folder)."""

    def status() -> str:
        return subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=all"],
            cwd=ROOT,
            capture_output=True,
            text=True,
        ).stdout

    before = status()
    yield
    assert status() == before, "a snippet wrote into the repository"


def workspace(directory: Path) -> Path:
    """A folder with the repository's inputs: data copied, code and pages linked."""
    for name in COPIED:
        shutil.copytree(ROOT / name, directory / name)
    for name in LINKED:
        (directory / name).symlink_to(ROOT / name)
    for package in ("train", "benchmarks", "agents"):  # importable from the folder, as from a clone
        for module in (ROOT / package).glob("*.py"):
            (directory / package / module.name).symlink_to(module)
    return directory


def environment() -> dict[str, str]:
    env = dict(os.environ)
    env["PATH"] = f"{Path(sys.executable).parent}{os.pathsep}{env.get('PATH', '')}"
    env.update(MPLBACKEND="Agg", SDL_VIDEODRIVER="dummy", NO_MKDOCS_2_WARNING="1", PYTHONWARNINGS="ignore")
    return env


def run_snippet(snippet: Snippet, directory: Path) -> str:
    code = snippet.runnable()
    if snippet.lang == "python":
        (directory / "snippet.py").write_text(code + "\n")
        command = [sys.executable, "snippet.py"]
    else:
        (directory / "snippet.sh").write_text(code + "\n")
        command = ["bash", "-e", "-o", "pipefail", "snippet.sh"]
    result = subprocess.run(
        command, cwd=directory, capture_output=True, text=True, env=environment(), timeout=1800
    )
    assert result.returncode == 0, f"{snippet.name} failed:\n{result.stdout[-3000:]}\n{result.stderr[-5000:]}"
    return result.stdout


def check_output(snippet: Snippet, stdout: str) -> None:
    """The quoted lines appear together, in order, in what the snippet printed."""
    if snippet.expected is None:
        return
    lines = [line.rstrip() for line in stdout.splitlines()]
    expected = [line.rstrip() for line in snippet.expected]
    n = len(expected)
    found = any(lines[i : i + n] == expected for i in range(len(lines) - n + 1))
    assert found, f"{snippet.name} printed\n{stdout}\nnot the quoted\n" + "\n".join(expected)


@pytest.mark.parametrize(
    "snippet", [pytest.param(s, id=s.name, marks=[pytest.mark.slow] if s.slow else []) for s in RUN]
)
def test_snippet_runs_and_prints_what_the_page_says(
    snippet: Snippet, tmp_path: Path, repository_untouched: None
) -> None:
    check_output(snippet, run_snippet(snippet, workspace(tmp_path)))


# Commands that are parsed, not run ------------------------------------------------------------------


def check_command(words: list[str]) -> None:
    """Parse one command line with the parser of the command it names; the inputs it names exist."""
    program, args = words[0], words[1:]
    if program in EXTERNAL:
        return
    if program in ("python", "python3"):
        assert args[:1] == ["-m"] and len(args) >= 2, f"{words}: expected python3 -m MODULE"
        module, args = args[1], args[2:]
        if module.startswith("benchmarks.") or module.startswith("rl_zoo3."):
            # a module of the repository's folder (benchmarks is installed too, for its console scripts)
            path = ROOT / (module.replace(".", "/") + ".py")
            assert module.startswith("rl_zoo3.") or path.is_file(), f"{words}: no module {module}"
            return
    else:
        assert program in CONSOLE_SCRIPTS, f"{words}: not a command of this project"
        module = CONSOLE_SCRIPTS[program]
    parser = importlib.import_module(module).build_parser()
    try:
        parser.parse_args(args)
    except SystemExit as error:
        raise AssertionError(f"{shlex.join(words)}: its parser refuses it") from error
    for arg in args:
        if re.match(r"(train/configs|agents/pretrained)/", arg) and not re.search(r"[*?{]", arg):
            assert (ROOT / arg).exists(), f"{arg} does not exist"


RECORD = """
__record() {{ for a in "$@"; do printf '%s\\0' "$a"; done; printf '\\n'; }} >> "{log}"
{functions}
python3() {{ __record python3 "$@"; }}
python() {{ __record python "$@"; }}
"""


@pytest.mark.parametrize("snippet", [pytest.param(s, id=s.name) for s in PARSE_ONLY])
def test_parse_only_snippet_parses(snippet: Snippet, tmp_path: Path) -> None:
    """The block runs in bash with this project's commands replaced by a record of their arguments."""
    log = tmp_path / "commands.log"
    functions = "\n".join(f'{name}() {{ __record {name} "$@"; }}' for name in (*CONSOLE_SCRIPTS, *EXTERNAL))
    script = RECORD.format(log=log, functions=functions) + snippet.runnable()
    result = subprocess.run(["bash", "-e", "-c", script], cwd=tmp_path, capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    records = [line.split("\0")[:-1] for line in log.read_text().splitlines()]
    assert records, f"{snippet.name}: no command"
    for words in records:
        check_command(words)


def inline_commands() -> list[tuple[str, str]]:
    """Complete commands quoted inline in the text (a code span with ``--out`` or ``--config``)."""
    starts = (*CONSOLE_SCRIPTS, "python3 -m ", "python -m ")
    found = []
    for path in DOC_FILES:
        text = BLOCK.sub("", path.read_text()).replace("\n", " ")
        for match in re.finditer(r"`([^`]+)`", text):
            span = match.group(1)
            if span.startswith(starts) and re.search(r"--(out|config)\b", span):
                found.append((f"{path.relative_to(ROOT)}", span))
    return found


@pytest.mark.parametrize(("page", "command"), inline_commands())
def test_inline_command_parses(page: str, command: str) -> None:
    check_command(shlex.split(command))


def test_a_wrong_command_is_caught() -> None:
    with pytest.raises(AssertionError, match="refuses"):
        check_command(["mecanum-eval", "--policy", "pid", "--no-such-flag"])
    with pytest.raises(AssertionError, match="does not exist"):
        check_command(["mecanum-train", "--config", "train/configs/no_such.yaml"])
    wrong = Snippet(ROOT / "README.md", 1, "python", "print(1)", expected=["2"])
    with pytest.raises(AssertionError, match="not the quoted"):
        check_output(wrong, "1\n")


def test_the_readme_links_to_pages_that_exist() -> None:
    links = re.findall(r"\]\(([^)#]+)(?:#[^)]*)?\)", (ROOT / "README.md").read_text())
    assert any(link.startswith("docs/") for link in links)
    missing = [link for link in links if "://" not in link and not (ROOT / link).exists()]
    assert not missing, missing
