"""``langcompo shell``: prompting a live ManiSkill scene at the terminal.

The interactive form of the paper's multi-object, language-conditioned setting (Sec. V-B): one
scene with several instances per category (the task's prompt set, ``prompts/<task>.yaml``, says
which) stays open; the user types one prompt per object slot ("red ball, blue box"); each line is
segmented against the *current* camera image, turned into latents by the search of Algorithm 1,
into a trajectory by the temporal MoE (Sec. IV-D) and executed, and the scene carries on from where
the execution left it. A task whose env builds only its own objects (ManiSkill's stock tasks, the
paper's four tasks, box_in_drawer) opens its own scene instead, and each prompt after the first runs
on a fresh layout of the task (the next seed). The run names its task, so ``langcompo shell
--model RUN`` opens any run; a task without a written prompt set gets one derived from its spec.
Each step is judged on the instances the prompts name (:mod:`langcompo.trial.judge`). The
generation's summary (objects found, panel path) is printed before the
robot moves and the result after it; the step's panel and video are written on a background thread
(``python -m bench.shell`` times each part). It is a :class:`~langcompo.trial.TrialSession`
driven line by line, so ``save FILE`` writes exactly the trial script that ``langcompo trial``
replays.

Commands: ``reset [seed]``, ``scene``, ``segmenter NAME``, ``history``, ``save FILE``, ``help``,
``quit``. Line editing, Tab completion (commands, the prompt set, the vocabulary, instance names)
and history kept across sessions come from GNU readline. Every error prints one line and the
session goes on; Ctrl-C stops a running execution (the scene stays where the robot left it) and
Ctrl-D quits.
"""

from __future__ import annotations

import os
import time
from pathlib import Path
from types import ModuleType

from rich.console import Console

from langcompo.errors import LangcompoError, print_error
from langcompo.io import write_json
from langcompo.pipeline import Generation
from langcompo.segment.instruction import InstructionError, line_prompts
from langcompo.trial import (
    PromptSet,
    StepResult,
    TrialSession,
    VideoConfig,
    load_prompt_set,
    results_table,
    save_trial_script,
)

COMMANDS = ("reset", "scene", "segmenter", "history", "save", "help", "quit")
HELP = {
    "PROMPT, PROMPT": "one prompt per object slot: segment the scene, generate, execute",
    "reset [seed]": "a new scene drawn from the seed (default: the next seed)",
    "scene": "write a PNG of the current camera image with the last prompts' masks",
    "segmenter NAME": "switch segmentation backend (embedded, grounded-sam, oracle)",
    "history": "the steps run so far",
    "save FILE": "write the session as a trial script (`langcompo trial FILE` replays it)",
    "help": "this list",
    "quit": "leave (also Ctrl-D)",
}


def default_history_file() -> Path:
    """``$XDG_STATE_HOME/langcompo/shell_history`` (default ``~/.local/state/...``)."""
    state = os.environ.get("XDG_STATE_HOME") or str(Path.home() / ".local" / "state")
    return Path(state) / "langcompo" / "shell_history"


def completion_words(prompt_set: PromptSet, instance_ids: list[str]) -> list[str]:
    """What Tab completes: commands, the task's prompt set, the vocabulary's phrasings (bare and
    with colours) and instance names."""
    from langcompo.segment.vocabulary import load_vocabulary

    vocab = load_vocabulary()
    words = [*COMMANDS, *prompt_set.phrases(), *(i.replace("_", " ") for i in instance_ids)]
    for split in ("train", "held_out"):
        words += vocab.all_prompts(split)
    return sorted(dict.fromkeys(words))


class Completer:
    """readline completer over comma-separated prompts: completes the fragment after the last comma."""

    def __init__(self, words: list[str]):
        self.words = words
        self.matches: list[str] = []

    def __call__(self, text: str, state: int) -> str | None:
        if state == 0:
            lead = text[: len(text) - len(text.lstrip())]
            frag = text.lstrip().lower()
            self.matches = [lead + w for w in self.words if w.startswith(frag)]
        return self.matches[state] if state < len(self.matches) else None


class Shell:
    """The read-eval-print loop over one :class:`TrialSession`."""

    def __init__(self, session: TrialSession, prompt_set: PromptSet, model: Path, out_dir: Path, seed: int,
                 console: Console, video: bool = True):
        self.session = session
        self.prompt_set = prompt_set
        self.model = model
        self.out_dir = out_dir
        self.seed = seed
        self.console = console
        self.video = video
        self.views = 0

    # -- output ----------------------------------------------------------------------------------
    def error(self, message: str) -> None:
        print_error(message, self.console)

    def say(self, message: str) -> None:
        self.console.print(message, highlight=False, soft_wrap=True)

    # -- commands --------------------------------------------------------------------------------
    def reset(self, seed: int) -> None:
        self.session.reset(self.prompt_set.scene, seed)
        self.seed = seed
        self.say(f"scene {len(self.session.scenes)} (seed {seed}): {self.scene_names()}")

    def scene_names(self) -> str:
        """The scene's objects by name; a stock task's (which lists no instances) by slot and prompt."""
        spec = self.session.spec
        listed = hasattr(self.session.env.unwrapped, "objects")
        return ", ".join(o.name if listed or o.slot is None else f"{spec.slots[o.slot].name} "
                         f"({spec.slots[o.slot].prompt})" for o in self.session.objects())

    def planned(self, row: StepResult, result: Generation) -> None:
        """The generation's summary, printed before the robot moves: what was found and the panel."""
        t = result.timings
        found = ", ".join(p for p, f in zip(row.prompts, row.found) if f)
        self.say(f"found {found}; trajectory of {len(result.trajectory.t)} steps (segment "
                 f"{t.get('segment_s', 0.0):.1f} s, search {t.get('search_s', 0.0):.1f} s)  panel "
                 f"{row.files.get('panel', '-')}")

    def execute(self, prompts: list[str]) -> StepResult:
        self.session.flush(wait=False)  # a failed background write of an earlier step is reported here
        if self.session.own_scene and self.session.scene.steps:  # each prompt on a fresh layout
            self.reset(self.seed + 1)
        s, k = len(self.session.scenes), len(self.session.scene.steps) + 1
        step_dir = self.out_dir / f"scene_{s:02d}_step_{k:02d}"
        row = self.session.step(prompts, out_dir=step_dir, video=self.video, on_plan=self.planned)
        self._write_session()
        if not row.all_found:
            self.error(row.error or "a prompt matched nothing")
            return row
        mark = "[green]success[/]" if row.success else "[red]failure[/]"
        files = "  ".join(f"{name} {path}" for name, path in row.files.items() if name in ("panel", "video"))
        self.say(f"{mark} in {row.seconds:.1f} s  {files}")
        if row.why:
            self.say(f"  {row.why}")
        return row

    def view(self) -> Path:
        """The current camera image with the last prompts' masks (the task's default prompts if none)."""
        from langcompo.segment.colorize import overlay_view, write_png

        prompts = self.session.last_masks[0] if self.session.last_masks else list(self.prompt_set.defaults)
        image, result = self.session.segment(prompts)
        self.views += 1
        path = self.out_dir / f"scene_{len(self.session.scenes):02d}_view_{self.views:02d}.png"
        write_png(path, overlay_view(image, result.masks, prompts))
        missing = result.missing(prompts)
        note = f" (not found: {', '.join(missing)})" if missing else ""
        self.say(f"wrote {path}: masks of {', '.join(prompts)}{note}")
        return path

    def save(self, target: str) -> Path:
        path = save_trial_script(self.session.script(model=str(self.model.resolve())),
                                 Path(target).expanduser())
        self.say(f"saved {path} ({sum(len(s.steps) for s in self.session.scenes)} steps); replay: langcompo "
                 f"trial {path}")
        if any(s.interrupted for s in self.session.scenes):
            self.say("note: an execution was interrupted in this session; its scene's replay may differ")
        return path

    def _write_session(self) -> None:
        rows = [r.to_json() for s in self.session.scenes for r in s.steps]
        write_json(self.out_dir / "session.json",
                   {"task": self.session.spec.name, "model": str(self.model), "steps": rows})

    def handle(self, line: str) -> bool:
        """Run one input line; False when the session should end. Errors print one line."""
        line = " ".join(line.split())
        if not line:
            return True
        word, _, rest = line.partition(" ")
        if "," not in line and word in COMMANDS:
            return self.command(word, rest)
        try:  # the comma form ("red ball, green box") or a sentence ("put the red ball in the green box")
            prompts = line_prompts(self.session.spec, line)
        except InstructionError as exc:
            self.error(f"{exc} (or type help)")
            return True
        self.execute(prompts)
        return True

    def command(self, word: str, rest: str) -> bool:
        if word == "quit":
            return False
        if word == "help":
            for usage, text in HELP.items():
                self.say(f"  {usage:<16} {text}")
        elif word == "reset":
            if rest and not rest.lstrip("-").isdigit():
                raise LangcompoError(f"reset takes an integer seed, got {rest!r}")
            self.reset(int(rest) if rest else self.seed + 1)
        elif word == "scene":
            self.view()
        elif word == "segmenter":
            if not rest:
                self.say(f"segmenter: {self.session.segmenter_name}")
            else:
                self.say(f"segmenter: {self.session.set_segmenter(rest)}")
        elif word == "history":
            rows = [r.to_json() for s in self.session.scenes for r in s.steps]
            if rows:
                self.console.print(results_table(rows, "history"))
            else:
                self.say("no steps yet")
        elif word == "save":
            if not rest:
                raise LangcompoError("save needs a file name: save FILE")
            self.save(rest)
        return True

    def loop(self) -> None:
        """Read lines until quit or Ctrl-D; Ctrl-C cancels the line or the running execution."""
        prompt = f"[bold cyan]{self.session.spec.name}>[/] "
        first = True
        while True:
            try:
                self.console.print(prompt, end="")
                if first:  # the one-off costs are paid while the first line is typed
                    self.session.warm_up(self.video)
                    first = False
                line = self.console.input()
            except EOFError:
                self.say("")
                return
            except KeyboardInterrupt:
                self.say("")
                continue
            try:
                if not self.handle(line):
                    return
            except KeyboardInterrupt:
                self.error("interrupted: the scene stays where the robot left it")
            except LangcompoError as exc:
                self.error(str(exc))
            except Exception as exc:  # noqa: BLE001 - a failed execution must not end the session
                self.error(f"{type(exc).__name__}: {exc}")


def _setup_readline(words: list[str], history_file: Path) -> ModuleType | None:
    """Line editing, Tab completion and persistent history; returns the readline module or None."""
    try:
        import readline
    except ImportError:  # not on every platform: the shell still works without editing
        return None
    readline.set_completer(Completer(words))
    readline.set_completer_delims(",")
    readline.parse_and_bind("tab: complete")
    history_file.parent.mkdir(parents=True, exist_ok=True)
    if history_file.is_file():
        readline.read_history_file(str(history_file))
    readline.set_history_length(1000)
    return readline


def open_shell(
    task: str | None,
    model: Path,
    instances: Path | None = None,
    seed: int = 0,
    segmenter: str | None = None,
    out_dir: Path | None = None,
    video: bool = True,
    split: str = "unseen",
    console: Console | None = None,
    video_config: VideoConfig | None = None,
) -> Shell:
    """The shell's start-up: load the run (``task``, if given, must be the run's), make the env
    (once, for the whole session), reset the first scene. Step files are written in the background
    (the result is printed first). Raises :class:`LangcompoError` (the session closed) when it
    cannot start."""
    from langcompo.pipeline import Run
    from langcompo.sim.objects import load_instances

    run = Run.load(model, task=task)
    prompt_set = load_prompt_set(run.task, instances=load_instances(instances or run.spec.instances_path()))
    session = TrialSession(run, segmenter, instances, split, video_config, background=True)
    try:
        if out_dir is None:
            out_dir = Path("runs") / "shell" / time.strftime("%Y%m%d-%H%M%S")
        out_dir = Path(out_dir)
        out_dir.mkdir(parents=True, exist_ok=True)
        shell = Shell(session, prompt_set, Path(model), out_dir, seed, console or Console(), video)
        shell.reset(seed)
    except LangcompoError:
        session.close()
        raise
    return shell


def shell_command(
    task: str | None,
    model: Path,
    instances: Path | None = None,
    seed: int = 0,
    segmenter: str | None = None,
    out_dir: Path | None = None,
    history_file: Path | None = None,
    video: bool = True,
    split: str = "unseen",
    console: Console | None = None,
) -> int:
    """``langcompo shell [TASK] --model RUN [--instances FILE] [--seed S] [--segmenter NAME] [--out DIR]``.

    Opens the scene of the run's task (``task``, if given, must be it) for ``seed`` and reads
    prompts until quit/Ctrl-D. Step files (panel.png, trajectory, rollout.mp4) and ``session.json``
    go to ``out_dir`` (default ``runs/shell/<time>``). Returns 0, or 2 after a one-line error when
    the session cannot start (missing model, a model of another task, unknown segmenter).
    """
    from langcompo.sim.objects import load_instances

    console = console or Console()
    try:
        shell = open_shell(task, model, instances, seed, segmenter, out_dir, video, split, console)
    except LangcompoError as exc:
        print_error(exc)
        return 2
    session, run = shell.session, shell.session.run
    ids = list(load_instances(instances or run.spec.instances_path()).instances)
    history = history_file or default_history_file()
    readline = _setup_readline(completion_words(shell.prompt_set, ids), history)
    fresh = " Each prompt runs on a fresh scene of the task." if session.own_scene else ""
    slots = ", ".join(run.spec.slot_names)
    console.print(f"{run.task}: {run.spec.description}{fresh} Type prompts ({slots}), or help.",
                  highlight=False)
    try:
        shell.loop()
    finally:
        session.close()
        if readline is not None:
            readline.write_history_file(str(history))
    return 0
