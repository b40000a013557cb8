"""README.md as a user reads it: its Python blocks run as written, every ``langcompo`` command it shows
is a command of the app with options it takes, the repository paths and links it names exist, and it
stays a guide of at most 400 lines."""

from __future__ import annotations

import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
TEXT = README.read_text()


def python_blocks() -> list[str]:
    """The fenced ```python blocks, in order."""
    return re.findall(r"^```python\n(.*?)^```", TEXT, flags=re.M | re.S)


def shown_commands() -> list[list[str]]:
    """Every ``langcompo ...`` command line of the bash blocks and the inline code spans, as tokens."""
    lines = []
    for block in re.findall(r"^```bash\n(.*?)^```", TEXT, flags=re.M | re.S):
        for line in block.replace("\\\n", " ").splitlines():
            lines.append(re.sub(r"\s#.*$", "", line))
    prose = re.sub(r"^```.*?^```", "", TEXT, flags=re.M | re.S)
    lines += [span.replace("\n", " ") for span in re.findall(r"`([^`]+)`", prose)]
    commands = []
    for line in lines:
        tokens = shlex.split(line)
        while tokens and re.fullmatch(r"[A-Z_]+=\S*", tokens[0]):  # VAR=value langcompo ...
            tokens.pop(0)
        if len(tokens) > 1 and tokens[0] == "langcompo":
            commands.append(tokens[1:])
    return commands


def test_the_readme_is_a_guide_of_at_most_400_lines() -> None:
    assert len(TEXT.splitlines()) <= 400


def test_every_langcompo_command_shown_is_a_command_with_its_options() -> None:
    import typer

    from langcompo.app import app

    root = typer.main.get_command(app)
    commands = shown_commands()
    assert len(commands) >= 20, commands  # the parse found the quickstart
    bad = []
    for tokens in commands:
        command, rest = root, list(tokens)
        while hasattr(command, "commands"):  # a group (Typer's own click classes)
            name = rest.pop(0) if rest else None
            if name not in command.commands:
                bad.append(f"langcompo {' '.join(tokens)}: no command {name!r}")
                break
            command = command.commands[name]
        else:
            options = {"--help"} | {o for p in command.params for o in (*p.opts, *p.secondary_opts)}
            for token in rest:
                name = token.split("=")[0]
                if name.startswith("-") and name not in options:
                    bad.append(f"langcompo {' '.join(tokens)}: {command.name} takes no {name}")
    assert bad == []


def test_the_repository_paths_and_links_the_readme_names_exist() -> None:
    named = set(re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", TEXT))  # markdown links and images
    named = {n for n in named if not re.match(r"[a-z]+://", n)}
    for tokens in shown_commands():
        named |= {t for t in tokens if re.fullmatch(r"(tasks|prompts|docs)/[a-z0-9_./-]+", t)}
    named |= set(re.findall(r"`((?:langcompo|tasks|prompts|docs|scripts)/[a-z0-9_./-]+)`", TEXT))
    named |= {f"{m.replace('.', '/')}.py" for m in re.findall(r"python -m (bench\.\w+)", TEXT)}
    assert len(named) >= 10, named
    assert sorted(n for n in named if not (ROOT / n).exists()) == []


def test_import_langcompo_is_cheap_and_the_api_is_at_the_top_level() -> None:
    code = (
        "import sys, langcompo\n"
        "heavy = ('torch', 'mani_skill', 'sapien', 'numpy')\n"
        "loaded = sorted(m for m in sys.modules if m.split('.')[0] in heavy)\n"
        "assert loaded == [], loaded\n"
        "names = [n for n in langcompo.__all__ if n != '__version__']\n"
        "assert all(callable(getattr(langcompo, n)) for n in names)\n"
        "print(langcompo.load_run.__module__, langcompo.Run.__name__)\n"
    )
    done = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["langcompo.api", "Run"]
    import langcompo

    with pytest.raises(AttributeError):
        langcompo.no_such_name  # noqa: B018


@pytest.fixture(scope="module")
def generated() -> dict:
    """The namespace the README's first Python block leaves, run from the checkout as a user would."""
    blocks = python_blocks()
    assert len(blocks) == 2, "the README shows the API in two blocks: generate, then execute"
    namespace: dict = {"__name__": "__readme__"}
    with pytest.MonkeyPatch.context() as patch:
        patch.chdir(ROOT)
        exec(compile(blocks[0], "README.md (python block 1)", "exec"), namespace)
    return namespace


def test_the_readme_generates_from_the_shipped_example(generated: dict) -> None:
    run, result = generated["run"], generated["result"]
    steps = sum(run.spec.phases.values())
    assert generated["positions"].shape == (steps, 3) and generated["quaternions"].shape == (steps, 4)
    assert result.trajectory.mu.shape[0] == steps
    assert result.perceived.masks.shape[0] == 2 and all(m.any() for m in result.perceived.masks)


@pytest.mark.sim
def test_the_readme_executes_in_maniskill(generated: dict) -> None:
    namespace = dict(generated)
    with pytest.MonkeyPatch.context() as patch:
        patch.chdir(ROOT)
        exec(compile(python_blocks()[1], "README.md (python block 2)", "exec"), namespace)
    assert namespace["outcome"].success
    assert len(namespace["report"]["episodes"]) == 1
