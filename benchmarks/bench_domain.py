"""What a model can judge, on the real data through the CLI (issue 9).

Leave one user out over the 4 users of ``../shared/data/hand-polhemus-dataset``:

1. ``prehension import`` both folders once, with their ``--label task=...``;
2. for each held-out user, ``prehension train`` on the other users' sessions;
3. ``prehension classify MODEL ... --json`` on the held-out user's sessions whole,
   cut after 20 % of their blocks by ``../shared/tools/cut_traj.py`` (a
   recording that stopped early), and on one of them repeated 200 times.

The table counts the inputs flagged ``"in_distribution": false``: none of the
held-out or cut ones should be, every repeated one should.

Run: ``.venv/bin/python -m benchmarks.bench_domain [WORKDIR]`` (a temporary
folder by default; about a minute of CPU).
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
import tempfile
from pathlib import Path

SHARED = Path(__file__).resolve().parents[2] / "shared"
DATASET = SHARED / "data" / "hand-polhemus-dataset"
CUT_TOOL = SHARED / "tools" / "cut_traj.py"
FOLDERS = {"pick_and_place": "pick-and-place", "placements_removals": "place-or-remove"}
CUT_PERCENT = 20
REPEATS = 200


def _prehension(*args: str | Path) -> subprocess.CompletedProcess[str]:
    command = [str(Path(sys.executable).with_name("prehension")), *map(str, args)]
    return subprocess.run(command, capture_output=True, text=True, check=False)


def _flags(model: Path, inputs: list[Path]) -> tuple[int, int, int]:
    """(inputs, flagged out of distribution, warnings on stderr)."""
    done = _prehension("classify", model, *inputs, "--json")
    if done.returncode != 0:
        raise SystemExit(f"classify failed: {done.stderr.strip()}")
    rows = [json.loads(line) for line in done.stdout.splitlines()]
    warnings = sum("prehension: warning:" in line for line in done.stderr.splitlines())
    return len(rows), sum(not r["in_distribution"] for r in rows), warnings


def main(work: Path | None = None) -> None:
    if work is None:
        with tempfile.TemporaryDirectory() as tmp:
            main(Path(tmp))
        return
    imported = work / "imported"
    for folder, label in FOLDERS.items():
        if not (imported / folder).is_dir():
            _prehension("import", DATASET / folder, "-o", imported / folder,
                        "--label", f"task={label}")
    cut = work / f"cut{CUT_PERCENT}"
    if not cut.is_dir():
        subprocess.run([sys.executable, str(CUT_TOOL), str(DATASET), str(cut),
                        str(CUT_PERCENT)], check=True)
    sessions = sorted(imported.glob("*/*.mcap"))
    users = sorted({re.match(r"(user\d+)_", p.name)[1] for p in sessions})  # type: ignore[index]
    print(f"| held-out user | whole: flagged / n | cut {CUT_PERCENT} %: flagged / n | "
          f"repeated x{REPEATS}: flagged / warned |")
    print("| --- | --- | --- | --- |")
    for user in users:
        model = work / f"without-{user}.json"
        train = [p for p in sessions if not p.name.startswith(f"{user}_")]
        done = _prehension("train", *train, "--target", "task", "-o", model, "--overwrite")
        if done.returncode != 0:
            raise SystemExit(f"train failed: {done.stderr.strip()}")
        whole = [p for p in sessions if p.name.startswith(f"{user}_")]
        cuts = sorted(cut.glob(f"*_{user}_*.traj"))
        source = sorted((DATASET / "pick_and_place").glob(f"{user}_*.traj"))[0]
        blocks = [b for b in source.read_text().split("\n\n") if b.strip()]
        repeated = work / f"{source.stem}x{REPEATS}.traj"
        repeated.write_text("\n\n".join(blocks * REPEATS) + "\n\n")
        n, out, _ = _flags(model, whole)
        nc, outc, _ = _flags(model, cuts)
        _, outr, warned = _flags(model, [repeated])
        print(f"| {user} | {out} / {n} | {outc} / {nc} | {outr} / {warned} "
              f"({len(blocks) * REPEATS / 100:.0f} s) |")


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else None)
