"""Online recognition of multimodal sessions of unseen subjects, through the CLI.

The issue-7 protocol for tracker + CyberGlove + Tekscan recordings:

1. ``prehension simulate TRAIN --subjects 12 --trials 2 --seed 11`` (MCAP files)
   and ``prehension train TRAIN --target grasp`` / ``--target task``;
2. ``prehension simulate TEST --raw --subjects 10 --trials 2 --seed 23``: raw
   session folders of other subjects (the subjects' styles are drawn from the
   seed, so none of them is a training subject);
3. every test folder is cut at 20 / 40 / 60 / 80 % of its duration (the last
   tracker frame's time) as a recording that stopped there would be: each
   device file keeps the samples up to the cut (Polhemus frames, CyberGlove
   rows, Tekscan frames with its ``END_FRAME`` header), and ``session.json``
   loses the generator's ground truth; the whole folders are the 100 % row;
4. ``prehension classify MODEL CUT/* --json`` for each target and cut.

The answer is right when the label matches the test folder's own label. The
table gives, per target and cut, accuracy, the exit codes, the number of wrong
answers, their mean and largest confidence, and the mean confidence of all
answers.

Run: ``.venv/bin/python -m benchmarks.bench_online_multimodal [WORKDIR]``
(a temporary folder by default; a few minutes of CPU).
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

#: Cut points, percent of each session's duration (100 = the whole folder).
PERCENTS = (20, 40, 60, 80, 100)
#: Training and test sets: subjects, trials per (task, grasp) pair, seed.
TRAIN = (12, 2, 11)
TEST = (10, 2, 23)
TARGETS = ("grasp", "task")


def _prehension() -> str:
    exe = Path(sys.executable).with_name("prehension")
    return str(exe) if exe.exists() else "prehension"


def _run(args: list[str]) -> subprocess.CompletedProcess[str]:
    done = subprocess.run(args, capture_output=True, text=True, check=False)
    return done


def _check(done: subprocess.CompletedProcess[str], what: str) -> None:
    if done.returncode != 0:
        raise RuntimeError(f"{what}: exit {done.returncode}: {done.stderr.strip()}")


def cut_raw_folder(source: Path, target: Path, fraction: float) -> None:
    """Copy the raw session folder ``source`` to ``target`` as if the recording
    had stopped after ``fraction`` of its duration."""
    meta = json.loads((source / "session.json").read_text())
    tracker = meta["polhemus"]
    rate = float(tracker["rate_hz"])
    lines = (source / tracker["file"]).read_text().splitlines()
    last_frame = max(int(line.split()[1]) for line in lines if line.strip())
    t_cut = fraction * last_frame / rate
    target.mkdir(parents=True)
    kept = [line for line in lines if line.strip() and int(line.split()[1]) / rate <= t_cut]
    (target / tracker["file"]).write_text("\n".join(kept) + "\n")
    glove = meta["cyberglove"]["file"]
    rows = (source / glove).read_text().splitlines()
    (target / glove).write_text("\n".join(
        r for r in rows if r.startswith("#") or not r.strip() or float(r.split()[0]) <= t_cut
    ) + "\n")
    _cut_tekscan(source / meta["tekscan"]["file"], target / meta["tekscan"]["file"], t_cut)
    meta.pop("truth", None)
    (target / "session.json").write_text(json.dumps(meta, indent=2) + "\n")


def _cut_tekscan(source: Path, target: Path, t_cut: float) -> None:
    """Keep the Tekscan frames up to ``t_cut`` and say so in ``END_FRAME``."""
    lines = source.read_text().splitlines()
    header_end = next(i for i, line in enumerate(lines) if line.startswith("Frame "))
    header = lines[:header_end]
    fields = {line.split(" ", 1)[0]: line.split(" ", 1)[1] for line in header if " " in line}
    period = float(fields["SECONDS_PER_FRAME"])
    first = int(fields["START_FRAME"])
    body: list[str] = []
    last = first - 1
    for line in lines[header_end:]:
        if line.startswith("Frame "):
            number = int(line.split()[1])
            if (number - first) * period > t_cut + 1e-9:
                break
            last = number
        body.append(line)
    header = [f"END_FRAME {last}" if line.startswith("END_FRAME ") else line for line in header]
    target.write_text("\n".join(header + body) + "\n")


def main(argv: list[str] | None = None) -> None:
    """Print the table of the multimodal cut protocol through the CLI."""
    args = sys.argv[1:] if argv is None else argv
    started = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(args[0]) if args else Path(tmp)
        train, test = work / "train", work / "test"
        for folder, (subjects, trials, seed), extra in ((train, TRAIN, []),
                                                        (test, TEST, ["--raw"])):
            if not folder.exists():
                _check(_run([_prehension(), "simulate", str(folder), "--subjects",
                             str(subjects), "--trials", str(trials), "--seed", str(seed),
                             *extra]), f"simulate {folder}")
        models = {}
        for target in TARGETS:
            models[target] = work / f"{target}.json"
            if not models[target].exists():
                print(f"train {target} ...", file=sys.stderr, flush=True)
                _check(_run([_prehension(), "train", str(train), "--target", target, "-o",
                             str(models[target])]), f"train {target}")
        sessions = sorted(p for p in test.iterdir() if (p / "session.json").is_file())
        truth = {p.name: json.loads((p / "session.json").read_text()) for p in sessions}
        rows: dict[tuple[str, int], list[dict]] = {}
        for pct in PERCENTS:
            folder = work / f"cut{pct}"
            if not folder.exists():
                for p in sessions:
                    if pct == 100:
                        shutil.copytree(p, folder / p.name)
                    else:
                        cut_raw_folder(p, folder / p.name, pct / 100.0)
            inputs = [str(folder / p.name) for p in sessions]
            for target in TARGETS:
                print(f"classify {target} at {pct} % ...", file=sys.stderr, flush=True)
                done = _run([_prehension(), "classify", str(models[target]), *inputs,
                             "--json"])
                found = [json.loads(line) for line in done.stdout.splitlines() if line.strip()]
                for row in found:
                    row["exit"] = done.returncode
                if done.returncode != 0 or len(found) != len(inputs):
                    found.append({"input": "?", "exit": done.returncode,
                                  "error": done.stderr.strip()})
                rows[target, pct] = found
    load = os.getloadavg()[0]
    print(f"Multimodal sessions of unseen subjects through the CLI: train on "
          f"{TRAIN[0]} simulated subjects x {TRAIN[1]} trials x 4 (seed {TRAIN[2]}), classify "
          f"{TEST[0]} others x {TEST[1]} x 4 (seed {TEST[2]}, raw folders) cut at each "
          f"fraction of their duration; {time.perf_counter() - started:.0f} s, "
          f"load {load:.1f}\n")
    print("| target | seen | n | accuracy | wrong | their mean / largest confidence "
          "| mean confidence | exit codes |")
    print("| --- | ---: | ---: | ---: | ---: | ---: | ---: | --- |")
    for target in TARGETS:
        for pct in PERCENTS:
            found = rows[target, pct]
            good = [r for r in found if "label" in r]
            right = [r["label"] == truth[Path(r["input"]).name][target] for r in good]
            wrong = [r["confidence"] for r, ok in zip(good, right, strict=True) if not ok]
            codes = sorted({r["exit"] for r in found})
            spread = f"{sum(wrong) / len(wrong):.3f} / {max(wrong):.3f}" if wrong else "-"
            mean = sum(r["confidence"] for r in good) / max(1, len(good))
            print(f"| {target} | {pct} % | {len(good)} | {sum(right) / max(1, len(good)):.3f} | "
                  f"{len(wrong)} | {spread} | {mean:.3f} | {', '.join(map(str, codes))} |")


if __name__ == "__main__":
    main()
