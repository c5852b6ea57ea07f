"""`python -m tools new-chapter`: start a chapter that tangles, builds, checks and runs
its smoke as it is.

It writes, in one transaction: the chapter source (the book's sections, a program of
three regions that rolls the scripted expert out on the fixed held-out starts through
`curriculum/common`, one declared run `smoke`), its entry in book/_toc.yml, the tangled
program and the notebook. The author then replaces the program's regions with the
chapter's own, region by region, and every tool keeps working at each step, because
nothing about a chapter lives outside its source. Nothing here is specific to one
chapter: a new chapter needs no change in tools/.

Refused, with one line and nothing written: a number or slug another chapter has, a
phase folder under chapters/ that does not exist, a name that is not a file stem.
"""

import re
from pathlib import Path

from tools.chapter import load_chapters, parse_chapter
from tools.errors import UserError
from tools.writer import Transaction

NUMBER = re.compile(r"^(?P<phase>\d+)\.(?P<index>\d+)$")
NAME = re.compile(r"^[a-z][a-z0-9_]*$")
TOC = Path("book/_toc.yml")
PLAN = Path("book/plan.md")  # the plan of the book: planned and written chapters

CHAPTER = """\
---
jupytext:
  text_representation:
    format_name: myst
kernelspec:
  name: python3
  display_name: Python 3
  language: python
zero2robot:
  slug: {slug}
  files:
    {name}.py: {program}
  runs:  # `python -m tools results --chapter {slug}` runs these into results/{slug}/
    smoke: {{script: {name}.py, flags: "--smoke"}}  # timed: the CI-sized run
---

# Chapter {number} · {title}

*One sentence: what the reader will be able to do, and what it will cost them.*

```{{colab}}
```

Every command on this page runs from the root of the repository with its virtual
environment activated; [Run it yourself](../../book/run-it-yourself.md) gets the code and
sets it up.

## By the end you can

1. Say what this chapter's program does, line by line.

## See it work

What the reader sees first: a figure, a number or the playground, rendered from a run.

## The problem

Why this chapter exists, and what the chapters before it left open.

## Build

The program, one region at a time; every line of `{name}.py` is on this page.

```{{code-cell}} python
:region: {name}.py#setup
\"\"\"Chapter {number}, {title}: the scripted expert on the book's fixed held-out starts.

A starting point made by `python -m tools new-chapter`: replace each region with the
chapter's own program, keeping the flags at the top and one --seed for every draw.

    python {program} --smoke
\"\"\"

import argparse
import json
from pathlib import Path

import numpy as np

from curriculum.common.envs.pusht import PushTBatch, PushTEnv
from curriculum.common.envs.pusht.scripted_expert import ScriptedExpert
from curriculum.common.evaluation import (
    EVAL_STARTS,
    episode_records,
    held_out_seeds,
    summary,
)
from curriculum.common.flags import positive, seed
from curriculum.common.outputs import StagedOutput
from curriculum.common.seeding import set_seed

parser = argparse.ArgumentParser(description=__doc__.split("\\n\\n")[0])
parser.add_argument("--out", type=Path, default=Path("outputs/{slug}"),
                    help="this run's folder: new, empty or an earlier run's")
parser.add_argument("--seed", type=seed, default=0, help="for every random draw below")
parser.add_argument("--eval_episodes", type=positive(int, most=EVAL_STARTS),
                    default=EVAL_STARTS, help="how many of the fixed held-out starts")
parser.add_argument("--smoke", action="store_true", help="5 starts: for CI")
args = parser.parse_args()
if args.smoke:
    args.eval_episodes = 5
rng = set_seed(args.seed)  # the one Generator every draw comes from
out = StagedOutput(args.out, kind="{slug}-run", program="{name}.py")
```

```{{code-cell}} python
:region: {name}.py#rollout
def rollout(act, envs, seeds):
    \"\"\"One episode per start seed, all at once; one record per episode.\"\"\"
    obs = envs.reset(seeds)
    start_distance = PushTEnv.block_target_distance(obs)
    returns, done = np.zeros(len(seeds)), np.zeros(len(seeds), dtype=bool)
    pusher_xy = [obs[:, :2]]
    while not done.all():
        obs, reward, done, info = envs.step(act(obs))
        returns += reward
        pusher_xy.append(obs[:, :2])
    return episode_records(seeds, start_distance, np.stack(pusher_xy), returns, info,
                           envs.steps)
```

```{{code-cell}} python
:region: {name}.py#main
seeds = held_out_seeds(args.eval_episodes)
experts = [ScriptedExpert() for _ in seeds]  # each keeps its own episode's phase
for expert in experts:
    expert.reset()


def act(obs):  # one expert per episode: obs[N, 10] in, actions[N, 2] out
    return np.stack([e.act(o) for e, o in zip(experts, obs, strict=True)])


episodes = rollout(act, PushTBatch(), seeds)
metrics = {{"seed": args.seed, "smoke": args.smoke, "eval_episodes": args.eval_episodes,
           "episodes": episodes}} | summary(episodes)
metrics_text = json.dumps(metrics, indent=2, sort_keys=True) + "\\n"
(out.path / "metrics.json").write_text(metrics_text, encoding="utf-8")
out.commit()  # --out now holds this run, all of it
print(f"{{metrics['successes']}}/{{args.eval_episodes}} starts solved: {{args.out}}")
```

## Run it

```bash
python {program} --smoke
```

:::{{wallclock}}
:run: smoke
:::

## Break it

One change that makes the program fail in a way the reader can predict and measure.

## Exercises

At least two, each with a check that passes on the solution and fails on the shipped file.

## What's next

The chapter after this one, linked.

## Colophon

```{{colophon}}
```
"""


def plan(
    root: Path, number: str, name: str, title: str, phase: str, part: str | None
) -> Transaction:
    """Everything the new chapter needs, planned (nothing written); UserError when
    the chapter cannot be made as asked."""
    root = root.resolve()
    where = "new-chapter"
    match = NUMBER.match(number)
    if not match:
        raise UserError(where, None, f"--number {number!r} is not PHASE.INDEX (0.4)")
    if not NAME.match(name):
        raise UserError(
            where, None, f"--name {name!r} is not a file stem (teleop, dagger_loop)"
        )
    if not title.strip() or "\n" in title:
        raise UserError(where, None, "--title must be one non-empty line")
    folder = root / "chapters" / phase
    if not folder.is_dir():
        raise UserError(
            f"chapters/{phase}",
            None,
            "no such phase folder; make it first (and give --part, its caption in the"
            " table of contents)",
        )
    slug = f"ch{number}-{name.replace('_', '-')}"
    stem = f"ch{number}_{name}"
    chapters = load_chapters(root)
    for other in chapters:
        other_number = re.match(r"ch(\d+\.\d+)[_-]", other.path.name)
        if other.slug == slug:
            raise UserError(other.rel, None, f"already has slug {slug}")
        if other_number and other_number[1] == number:
            raise UserError(other.rel, None, f"is already chapter {number}")
    path = folder / f"{stem}.md"
    program = f"curriculum/{phase}/{stem}/{name}.py"
    text = CHAPTER.format(
        slug=slug, name=name, program=program, number=number, title=title.strip()
    )
    chapter = parse_chapter(path, root, text=text)  # the template must parse
    toc_rel = f"chapters/{phase}/{stem}"
    transaction = Transaction(root)
    transaction.write(path.relative_to(root), text)
    transaction.write(TOC, toc_with(root, toc_rel, phase, part))
    if (root / PLAN).is_file():
        transaction.write(PLAN, plan_with(root, number, title.strip(), f"{toc_rel}.md"))
    from tools import notebooks, tangle

    for file_rel, content in tangle.planned_files(chapter).items():
        if (root / file_rel).exists():
            raise UserError(file_rel, None, "already exists; nothing was written")
        transaction.write(Path(file_rel), content)
    notebook_plan, _, _ = notebooks.plan(root, chapters=[chapter])
    for target, content in notebook_plan.planned.items():
        if target.exists():
            raise UserError(target.relative_to(root).as_posix(), None, "already exists")
        transaction.write(target.relative_to(root), content)
    return transaction


def plan_with(root: Path, number: str, title: str, chapter_rel: str) -> str:
    """book/plan.md with the chapter marked written and linked (tools/chapter_refs.py
    holds the plan to it): its planned line replaced, or a line appended."""
    lines = (root / PLAN).read_text(encoding="utf-8").split("\n")
    entry = f"- {number} [{title}](../{chapter_rel}) (**written**)."
    for index, line in enumerate(lines):
        if line.startswith(f"- {number} "):
            end = index + 1  # the entry's continuation lines go with it
            while end < len(lines) and lines[end].startswith("  "):
                end += 1
            return "\n".join(lines[:index] + [entry] + lines[end:])
    return "\n".join(lines).rstrip("\n") + f"\n{entry}\n"


def toc_with(root: Path, chapter_rel: str, phase: str, part: str | None) -> str:
    """book/_toc.yml with the chapter appended to its phase's part (the part that lists
    chapters/PHASE/...), or to a new part PART placed before the appendix."""
    text = (root / TOC).read_text(encoding="utf-8")
    lines = text.split("\n")
    prefix = f"      - file: chapters/{phase}/"
    listed = [i for i, line in enumerate(lines) if line.startswith(prefix)]
    if listed:
        if part:
            raise UserError(
                TOC.as_posix(),
                listed[0] + 1,
                f"chapters/{phase} already has a part; leave out --part",
            )
        lines.insert(listed[-1] + 1, f"      - file: {chapter_rel}")
        return "\n".join(lines)
    if not part:
        raise UserError(
            TOC.as_posix(),
            None,
            f"no part lists chapters/{phase}/ yet; give --part, its caption",
        )
    entry = [f'  - caption: "{part}"', "    chapters:", f"      - file: {chapter_rel}"]
    if "parts:" not in lines:  # a toc of one root page gets its first part
        lines = [*lines[: len(lines) - (lines[-1] == "")], "parts:", ""]
    lines[_part_position(lines, phase) : _part_position(lines, phase)] = entry
    return "\n".join(lines)


def _part_position(lines: list[str], phase: str) -> int:
    """Where a new part for PHASE goes: before the first part holding a later phase
    (phaseN_ folders, by N), else before the appendix, else at the end."""
    number = _phase_number(phase)
    caption = None
    for i, line in enumerate(lines):
        if line.startswith("  - caption:"):
            caption = i
            if "Appendix" in line:
                return i
        found = re.match(r"\s+- file: chapters/([^/]+)/", line)
        if found and caption is not None and number is not None:
            other = _phase_number(found[1])
            if other is not None and other > number:
                return caption
    return len(lines) - (lines[-1] == "")


def _phase_number(folder: str) -> int | None:
    match = re.match(r"phase(\d+)_", folder)
    return int(match[1]) if match else None
