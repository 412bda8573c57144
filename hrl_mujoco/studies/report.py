"""``hrl-mujoco report``: the tables of figures in README.md, docs/ and results/ written from the
committed result files.

Each generated block of a markdown file sits between ``<!-- report: NAME from SOURCES -->`` and
``<!-- /report -->`` (eval/doc_blocks.py); NAME is a key of BLOCKS, the registries of the block
modules listed in BLOCK_MODULES merged (each ``*_blocks.py`` sits beside the study whose
figures it publishes; hrl_mujoco/studies/blocks.py says what a registry holds). The prose
around the blocks is not touched. ``check`` compares the committed text with what ``write``
would give, block by block, and writes nothing.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from pathlib import Path
from types import ModuleType

from hrl_mujoco.base.errors import UserError
from hrl_mujoco.base.files import write_text
from hrl_mujoco.eval.doc_blocks import (
    Block,
    BlockError,
    begin_marker,
    find_blocks,
    first_difference,
    replace_blocks,
)
from hrl_mujoco.studies import (
    bench_blocks,
    benchmark_blocks,
    commonroad_blocks,
    design_blocks,
    learning_blocks,
    mpc_blocks,
    pipeline_blocks,
    reproducibility_blocks,
    sweep_blocks,
    table_blocks,
    transfer_blocks,
    tuning_blocks,
    vehicle_check_blocks,
)
from hrl_mujoco.studies.blocks import BlockSpec, Sources

# The markdown files that may hold blocks, as globs under the repository root.
DOCUMENTS = ("README.md", "docs/*.md", "results/**/*.md", "benchmarks/**/*.md")

# The modules whose BLOCKS make the registry; a new study's block module is added here.
BLOCK_MODULES = (table_blocks, pipeline_blocks, transfer_blocks, sweep_blocks, mpc_blocks,
                 tuning_blocks, vehicle_check_blocks, bench_blocks, commonroad_blocks,
                 design_blocks, reproducibility_blocks, benchmark_blocks, learning_blocks)


def registry(modules: Iterable[ModuleType]) -> dict[str, BlockSpec]:
    """The modules' BLOCKS in one mapping; a name two modules define is an error (a block's text
    has one maker)."""
    merged: dict[str, BlockSpec] = {}
    owner: dict[str, str] = {}
    for module in modules:
        for name, spec in module.BLOCKS.items():
            if name in merged:
                raise ValueError(f"report block '{name}' is defined in both {owner[name]} and "
                                 f"{module.__name__}")
            merged[name], owner[name] = spec, module.__name__
    return merged


BLOCKS = registry(BLOCK_MODULES)


def documents(root: Path) -> list[Path]:
    """The markdown files under ``root`` that may hold blocks, sorted, each once."""
    found = {p for pattern in DOCUMENTS for p in root.glob(pattern) if p.is_file()}
    return sorted(found)


def _generated(block: Block, src: Sources, where: str) -> tuple[tuple[str, ...], str]:
    spec = BLOCKS.get(block.name)
    if spec is None:
        raise UserError(f"{where}:{block.begin + 1}: unknown report block '{block.name}' "
                        f"(known: {', '.join(BLOCKS)})")
    return spec.sources, spec.make(src)


def _blocks(root: Path) -> Iterator[tuple[Path, str, list[Block]]]:
    for path in documents(root):
        text = path.read_text()
        where = str(path.relative_to(root))
        try:
            blocks = find_blocks(text, where)
        except BlockError as exc:
            raise UserError(str(exc)) from None
        if blocks:
            yield path, text, blocks


def differences(root: str | Path = ".") -> list[str]:
    """'file: block NAME (sources): line N: committed ... | generated ...' for every block whose
    committed text differs from what ``write`` would give (empty: all equal)."""
    root, found = Path(root), []
    src = Sources(root)
    for path, text, blocks in _blocks(root):
        where = str(path.relative_to(root))
        for block in blocks:
            sources, body = _generated(block, src, where)
            committed = "\n".join((begin_marker(block.name, block.sources), *block.body))
            generated = begin_marker(block.name, sources) + "\n" + body.rstrip("\n")
            diff = first_difference(committed, generated)
            if diff is not None:
                line, was, now = diff
                found.append(f"{where}: block {block.name} (from {', '.join(sources)}): line "
                             f"{block.begin + line} differs: committed '{was}', generated "
                             f"'{now}'")
    return found


def write(root: str | Path = ".") -> list[str]:
    """Rewrite every block from its sources; returns the files changed (relative paths)."""
    root, changed = Path(root), []
    src = Sources(root)
    for path, text, _ in list(_blocks(root)):  # every block made before any file is written
        where = str(path.relative_to(root))
        new = replace_blocks(text, lambda b, where=where: _generated(b, src, where))
        if new != text:
            changed.append((path, where, new))
    for path, _, new in changed:
        write_text(path, new)
    return [where for _, where, _ in changed]


def block_count(root: str | Path = ".") -> int:
    return sum(len(blocks) for _, _, blocks in _blocks(Path(root)))
