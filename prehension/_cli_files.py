"""Where the ``prehension`` commands write each input's output file (docs/cli.md); how
they write it is :class:`datasets.output.OutputPlan`."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import click

from datasets.errors import DatasetError


def source_name(path: Path) -> str:
    """``<source name>`` of an input: the folder's name or the file's stem."""
    return path.resolve().name if path.is_dir() else path.stem


def output_targets(out: Path, names: Sequence[str], single: bool,
                   sources: Sequence[object], *, suffixes: tuple[str, ...] = (".mcap",),
                   option: str = "-o") -> list[Path]:
    """Where each input's output file goes (``import``, ``segment -o``, ``classify -o``,
    ``track -o`` and ``--annotate``).

    OUT ending in one of ``suffixes`` is the one file to write, for one input
    (``single``). Any other OUT is a folder (made if needed) holding
    ``<name><suffixes[0]>`` for each input.

    Raises
    ------
    click.BadParameter
        OUT names one file but there are several inputs (exit code 2).
    DatasetError
        When two inputs have the same name (naming both sources).
    """
    names_a_file = out.suffix.lower() in suffixes and not out.is_dir()
    if single and names_a_file:
        return [out]
    if names_a_file:
        raise click.BadParameter(
            f"{out}: several inputs go into a folder of <source name>{suffixes[0]} files; "
            f"give a folder name (without {out.suffix})", param_hint=f"'{option}'")
    targets = [out / f"{name}{suffixes[0]}" for name in names]
    seen: dict[Path, object] = {}
    for source, target in zip(sources, targets, strict=True):
        if target in seen:
            raise DatasetError(f"{source}: same source name as {seen[target]}; "
                               f"expected distinct names to write {target.name}")
        seen[target] = source
    return targets
