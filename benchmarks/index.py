"""The index of ``benchmarks/results/``: one row per result file group, generated, never edited by hand.

Run from the repository's root::

    python -m benchmarks.index            # rewrites benchmarks/results/INDEX.md, docs/results_index.md and
                                          # docs/notes/benchmark_layout.md (the planned per-study folders)
    python -m benchmarks.index --check    # exits 1 when either file differs from what would be written

A *group* is the files of one result: ``<name>.json``, ``<name>.png``, ``<name>_runs.jsonl`` (a resumable run log),
``<name>_best.png``, ``<name>_training.json`` beside ``<name>.zip``, ... (:data:`GROUP_SUFFIXES`). Its *study* is the
script that wrote it: the one whose ``"what"`` sentence the group's JSON starts with, else the one named in
:data:`WRITTEN_BY` (files whose name does not start with their writer's), else the longest script name the group's
name starts with. The *variant* is the rest of the name. A group's headline numbers come from the first summary the
JSON has at its top level (:data:`SUMMARY_KEYS`); its command is the one the JSON records, else the study's script
with the option that names the variant's output (the variant's settings are in its JSON). The files are the committed
ones, in name order, so the output depends on nothing but them and the scripts: ``tests/test_results_index.py``
checks that the committed index is what this writes (regenerate it after adding a result).
"""

from __future__ import annotations

import argparse
import ast
import fnmatch
import json
import re
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from benchmarks.repo_paths import ROOT

BENCHMARKS = ROOT / "benchmarks"
RESULTS = BENCHMARKS / "results"
INDEX = RESULTS / "INDEX.md"
DOCS_PAGE = ROOT / "docs" / "results_index.md"
LAYOUT_PAGE = ROOT / "docs" / "notes" / "benchmark_layout.md"

#: modules of ``benchmarks/`` that write no results (helpers, this index, the results check)
NOT_STUDIES = frozenset({"__init__", "figures", "repo_paths", "small_dec_mdps", "index", "check_results"})
#: name endings that join a file to the group of the name before them (longest first)
GROUP_SUFFIXES = ("_training", "_runs", "_best", "_strip")
#: files (shell patterns on the file name) whose name does not start with the name of the script that wrote them
WRITTEN_BY = {
    "feeding_deployed_*.mp4": "feeding_pictures",
    "feeding_deployed_strip.png": "feeding_pictures",
    "feeding_episodes.png": "feeding_pictures",
    "zoo_entry_check_*_deployed_*.json": "feeding_deployed",
    "feeding_dec_airl.zip": "train_feeding_dec_airl",
    "feeding_dec_airl_bc.zip": "train_feeding_dec_airl",
    "feeding_ma_airl.zip": "train_feeding_dec_airl",
    "feeding_co_gail.zip": "train_feeding_dec_airl",
    "feeding_*_training.json": "train_feeding_dec_airl",
    "feeding_*_seed[0-9].zip": "feeding_table1",
    "feeding_ablation_deployed.zip": "feeding_table1",
    "feeding_dec_airl_deployed.zip": "feeding_table1",
    "feeding_dec_airl_deployed_seed[0-9].zip": "feeding_table1",
    "feeding_dec_airl_snapshots.json": "feeding_snapshots",
    "feeding_expert.zip": "train_feeding_expert",
    "feeding_expert.json": "train_feeding_expert",
    "onion_episode*": "onion_video",
    "onion_dec_airl_seed0.zip": "onion_video",
    "dec_ppo_learning_curve.png": "dec_ppo_vs_ppo",
}
#: top-level JSON members that hold a result's summary, in the order they are looked for
SUMMARY_KEYS = ("summary", "table", "variants", "median", "median_ratio", "median_ratio_to_uniform",
                "all_passed", "best", "tasks")
#: leaves of a summary shown in the headline column
HEADLINE_LEAVES = 3


@dataclass
class Group:
    """The files of one result."""

    study: str
    name: str
    files: list[Path] = field(default_factory=list)

    @property
    def variant(self) -> str:
        """The group's name after its study's (``""``: the study's default output)."""
        if self.name == self.study:
            return ""
        return self.name.removeprefix(self.study + "_") if self.name.startswith(self.study + "_") else self.name

    @property
    def size(self) -> int:
        return sum(p.stat().st_size for p in self.files)

    def json(self) -> dict[str, Any] | None:
        """The group's main JSON (``<name>.json``, else its first JSON file) when it is an object."""
        candidates = [p for p in self.files if p.suffix == ".json"]
        main = [p for p in candidates if p.stem == self.name] or candidates
        if not main:
            return None
        try:
            data = json.loads(main[0].read_text())
        except (OSError, ValueError):
            return None
        return data if isinstance(data, dict) else None


def scripts() -> dict[str, str]:
    """Each study script's name -> the first sentence of its docstring."""
    out = {}
    for path in sorted(BENCHMARKS.glob("*.py")):
        if path.stem in NOT_STUDIES:
            continue
        doc = ast.get_docstring(ast.parse(path.read_text())) or ""
        paragraph = " ".join(doc.split("\n\n")[0].split())
        match = re.match(r"(.+?[.?!])(\s|$)", paragraph)
        out[path.stem] = match.group(1) if match else paragraph
    return out


def _what_prefixes() -> dict[str, str]:
    """The start of each ``"what"`` sentence a script writes -> the script (string literals, f-strings' first
    literal part, ``__doc__.splitlines()[0]``)."""
    prefixes: dict[str, str] = {}
    for path in sorted(BENCHMARKS.glob("*.py")):
        if path.stem in NOT_STUDIES:
            continue
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            if not isinstance(node, ast.Dict):
                continue
            for key, value in zip(node.keys, node.values):
                if not (isinstance(key, ast.Constant) and key.value == "what"):
                    continue
                text = None
                if isinstance(value, ast.Constant) and isinstance(value.value, str):
                    text = value.value
                elif isinstance(value, ast.JoinedStr) and value.values and isinstance(value.values[0], ast.Constant):
                    text = value.values[0].value
                elif isinstance(value, ast.BinOp) and isinstance(value.left, ast.Constant):
                    text = str(value.left.value)
                elif "__doc__" in ast.unparse(value):
                    text = (ast.get_docstring(tree) or "").splitlines()[0]
                if text and len(text) >= 12:
                    prefixes[text] = path.stem
    return prefixes


def _written_by(path: Path) -> str | None:
    for pattern, script in WRITTEN_BY.items():
        if fnmatch.fnmatchcase(path.name, pattern):
            return script
    return None


def _study_of_file(path: Path, names: list[str], what: dict[str, str]) -> str:
    explicit = _written_by(path)
    if explicit:
        return explicit
    if path.suffix == ".json":
        try:
            data = json.loads(path.read_text())
        except (OSError, ValueError):
            data = None
        sentence = data.get("what") if isinstance(data, dict) else None
        if isinstance(sentence, str):
            matches = [(len(p), s) for p, s in what.items() if sentence.startswith(p)]
            if matches:
                return max(matches)[1]
    stem = _group_name(path)
    matching = [n for n in names if stem == n or stem.startswith(n + "_")]
    return max(matching, key=len) if matching else "other"


def _group_name(path: Path) -> str:
    name = path.name.split(".")[0] if not re.search(r"\d\.\d", path.name) else path.name.rsplit(".", 1)[0]
    for suffix in GROUP_SUFFIXES:
        if name.endswith(suffix):
            return name.removesuffix(suffix)
    return name


def result_files(folder: Path = RESULTS) -> list[Path]:
    """The result files under ``folder`` (any depth), the index itself left out, in name order."""
    skip = {INDEX.name, ".gitattributes", ".gitignore"}
    return sorted((p for p in folder.rglob("*") if p.is_file() and p.name not in skip),
                  key=lambda p: p.relative_to(folder).as_posix())


def groups(folder: Path = RESULTS) -> list[Group]:
    """Every result group under ``folder``, by study then name."""
    names = sorted(scripts())
    what = _what_prefixes()
    by_key: dict[tuple[str, str, str], Group] = {}
    for path in result_files(folder):
        # a file named in WRITTEN_BY is a group of its writer's even where its name joins another's files
        key = (path.parent.relative_to(folder).as_posix(), _written_by(path) or "", _group_name(path))
        by_key.setdefault(key, Group(study="", name=key[2])).files.append(path)
    for group in by_key.values():
        # the group's study: the one of its JSON when it has one, else of its first file
        main = sorted(group.files, key=lambda p: (p.suffix != ".json", p.name))[0]
        group.study = _study_of_file(main, names, what)
    return sorted(by_key.values(), key=lambda g: (g.study, g.variant, g.name))


def _number(value: Any) -> str:
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return f"{value:.3g}"
    return str(value)


def _leaves(value: Any, path: tuple[str, ...] = ()) -> list[tuple[tuple[str, ...], Any]]:
    """The scalar leaves of ``value`` (numbers, booleans, short strings such as ``"10/10"``); lists are skipped."""
    if isinstance(value, dict):
        out = []
        for key, item in value.items():
            out.extend(_leaves(item, (*path, str(key))))
        return out
    if isinstance(value, (bool, int, float)) or (isinstance(value, str) and len(value) <= 12):
        return [(path, value)]
    return []


def _short(name: str, width: int = 24) -> str:
    return name if len(name) <= width else name[: width - 1] + "…"


def headline(data: dict[str, Any] | None) -> str:
    """The first few numbers of the JSON's summary: medians where the summary has them (``a/b=1.0``)."""
    if not data:
        return ""
    for key in SUMMARY_KEYS:
        if key not in data:
            continue
        leaves = _leaves(data[key], (key,) if not isinstance(data[key], dict) else ())
        medians = [(p[:-1], v) for p, v in leaves if p and p[-1] == "median"]
        chosen = medians or leaves
        if not chosen:
            continue
        shown = [f"{'/'.join(_short(c) for c in p[-2:]) or key}={_number(v)}" for p, v in chosen[:HEADLINE_LEAVES]]
        more = len(chosen) - HEADLINE_LEAVES
        return ", ".join(shown) + (f" (+{more} more)" if more > 0 else "")
    return ""


def _options(script: str) -> dict[str, str]:
    """The script's command-line options -> the source of each one's default (``""`` when it has none)."""
    tree = ast.parse((BENCHMARKS / f"{script}.py").read_text())
    out = {}
    for node in ast.walk(tree):
        if isinstance(node, ast.Call) and getattr(node.func, "attr", None) == "add_argument":
            default = next((ast.unparse(k.value) for k in node.keywords if k.arg == "default"), "")
            for arg in node.args:
                if isinstance(arg, ast.Constant) and str(arg.value).startswith("--"):
                    out[str(arg.value)] = default
    return out


def command(group: Group, options: dict[str, dict[str, str]]) -> tuple[str, str]:
    """The command that reruns ``group`` and a note on it: the command its JSON records, else the study's script
    with the option that names the variant's output (its settings are then in its JSON)."""
    data = group.json() or {}
    for key in ("command", "commands"):
        recorded = data.get(key)
        if isinstance(recorded, list) and recorded and all(isinstance(c, str) for c in recorded):
            recorded = " ; ".join(recorded)
        if isinstance(recorded, str):
            return re.sub(r"python benchmarks/(\w+)\.py", r"python -m benchmarks.\1", recorded), "recorded"
    if group.study == "other":
        return "", ""
    base = f"python -m benchmarks.{group.study}"
    opts = options.setdefault(group.study, _options(group.study))
    defaults = " ".join(opts.get(o, "") for o in ("--output", "--output-name", "--output-dir"))
    if not group.variant or re.search(rf"[\"'/]{re.escape(group.name)}[.\"']", defaults):
        return base, ""
    match = re.fullmatch(r"(dec_ppo|dec_airl)_(onion|feeding)(?:_(.+))?", group.variant)
    if match and {"--algo", "--domain"} <= set(opts):
        algo, domain, rest = match.groups()
        if rest is None:
            return f"{base} --algo {algo} --domain {domain}", ""
        if "--name" in opts:
            return f"{base} --algo {algo} --domain {domain} --name {rest}", ""
    if "--variant" in opts:
        return f"{base} --variant {group.variant}", ""
    if "--output-name" in opts:
        return f"{base} --output-name {group.name}", "settings in its JSON"
    main = [p for p in group.files if p.stem == group.name and p.suffix == ".json"]
    if "--output" in opts and main and ".json" in opts["--output"]:
        return f"{base} --output {main[0].relative_to(ROOT).as_posix()}", "settings in its JSON"
    return base, "one of its outputs; settings in the script's docstring"


def _size(n: int) -> str:
    if n >= 1024 * 1024:
        return f"{n / (1024 * 1024):.1f} MB"
    return f"{max(1, round(n / 1024))} kB"


def _files(group: Group) -> str:
    parts = []
    for path in group.files:
        rel = path.relative_to(RESULTS).as_posix()
        parts.append(rel)
    return ", ".join(parts)


def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


HEADER = """\
Every file of `benchmarks/results/`, grouped by the study (the script of `benchmarks/`) that wrote it: one row per
result (its JSON, figure and run log together), with its size, the first numbers of its summary (medians where it has
them) and the command that reruns it. The variant's settings are in its JSON (`settings`, `extra_arguments`,
`gen_kwargs`, `config`); a command that names only the variant's output takes them from there. Generated by
`python -m benchmarks.index` (do not edit by hand; `tests/test_results_index.py` fails when it is stale).
"""


def render(folder: Path = RESULTS) -> str:
    """The index as Markdown."""
    all_groups = groups(folder)
    docs = scripts()
    options: dict[str, set[str]] = {}
    total = sum(g.size for g in all_groups)
    lines = ["# Benchmark results index", "", HEADER,
             f"{sum(len(g.files) for g in all_groups)} files in {len(all_groups)} results of "
             f"{len({g.study for g in all_groups})} studies, {_size(total)}.", ""]
    for study in sorted({g.study for g in all_groups}):
        lines += [f"## {study}", ""]
        if study in docs:
            lines += [f"`benchmarks/{study}.py`: {docs[study]}", ""]
        lines += ["| variant | files | size | headline | rerun |", "|---|---|---|---|---|"]
        for g in (g for g in all_groups if g.study == study):
            rerun, note = command(g, options)
            row = [g.variant or "(default)", _files(g), _size(g.size), headline(g.json()),
                   (f"`{rerun}`" if rerun else "") + (f" ({note})" if note else "")]
            lines.append("| " + " | ".join(_cell(c) for c in row) + " |")
        lines.append("")
    return "\n".join(lines)


LAYOUT_HEADER = """\
The planned layout of issue 37's "experiments as data": one folder per study, `benchmarks/<study>/`, holding its
configuration, its entry point (`python -m benchmarks.<study>` then runs `benchmarks/<study>/__main__.py`, the
script of today) and a README stating the study's question and its answer; its results under
`benchmarks/results/<study>/<variant>/` (`default/` for the script's own output). Nothing has moved yet: this page
is the mapping from today's flat `benchmarks/results/`, generated with the index (`python -m benchmarks.index`) from
the same grouping, so it follows every new result file. Studies named `other` have no writing script to move with.
Helpers that are no study (`figures`, `repo_paths`, `small_dec_mdps`) stay modules of `benchmarks/`; a study other
studies import from (`feeding`, `train_feeding_dec_airl`, `defaults_suite`, ...) keeps its name as a package, so
`from benchmarks.feeding import deployed_team` stands.
"""


def render_layout(folder: Path = RESULTS) -> str:
    """The planned per-study layout (the mapping from the flat results folder) as Markdown."""
    all_groups = groups(folder)
    docs = scripts()
    lines = ["# Planned benchmark layout", "", LAYOUT_HEADER]
    for study in sorted({g.study for g in all_groups}):
        lines += [f"## {study}", ""]
        if study in docs:
            lines += [f"- question (from the script's docstring): {docs[study]}",
                      f"- `benchmarks/{study}.py` -> `benchmarks/{study}/__main__.py`, README `benchmarks/{study}/README.md`"]
        for g in (g for g in all_groups if g.study == study):
            target = f"benchmarks/results/{study}/{g.variant or 'default'}/"
            names = ", ".join(p.relative_to(folder).as_posix() for p in g.files)
            lines.append(f"- {names} -> `{target}`")
        lines.append("")
    return "\n".join(lines)


def outputs(folder: Path = RESULTS) -> dict[Path, str]:
    """What :func:`main` writes: the index beside the results, the same page in the docs, the planned layout."""
    text = render(folder)
    return {INDEX: text, DOCS_PAGE: text, LAYOUT_PAGE: render_layout(folder)}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="write nothing; exit 1 when a file is stale")
    args = parser.parse_args(argv)
    stale = []
    for path, text in outputs().items():
        if path.exists() and path.read_text() == text:
            continue
        stale.append(path)
        if not args.check:
            path.write_text(text)
    for path in stale:
        print(f"{'stale' if args.check else 'wrote'}: {path.relative_to(ROOT).as_posix()}")
    return 1 if args.check and stale else 0


if __name__ == "__main__":
    sys.exit(main())
