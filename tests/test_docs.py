"""The documentation: a short README that navigates, pages whose generated parts are not stale, links that
resolve, examples that run, and every env argument documented with its true default."""

from __future__ import annotations

import ast
import glob
import importlib
import inspect
import json
import os
import re
import subprocess
import sys

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "scripts"))

import make_docs  # noqa: E402
import readme_tables  # noqa: E402

README = os.path.join(ROOT, "README.md")
DOCS = sorted(glob.glob(os.path.join(ROOT, "docs", "*.md")))


def read(path: str) -> str:
    return open(path, encoding="utf-8").read()


def anchors(text: str) -> set[str]:
    """GitHub's heading anchors of a markdown text (fenced code skipped; repeats get -1, -2, …)."""
    text = re.sub(r"^```.*?^```", "", text, flags=re.M | re.S)
    seen: dict[str, int] = {}
    out = set()
    for heading in re.findall(r"^#{1,6} (.+?)\s*$", text, flags=re.M):
        base = make_docs.slug(heading)
        k = seen.get(base, 0)
        out.add(base if k == 0 else f"{base}-{k}")
        seen[base] = k + 1
    return out


def links(text: str) -> list[str]:
    text = re.sub(r"^```.*?^```", "", text, flags=re.M | re.S)
    text = re.sub(r"`[^`\n]*`", "", text)
    return re.findall(r"\]\(([^)\s]+)\)", text)


def regions(text: str, name: str) -> str:
    begin, end = f"<!-- {name}:begin -->\n", f"<!-- {name}:end -->"
    assert text.count(begin) == 1 and text.count(end) == 1, f"markers of {name!r}"
    return text[text.index(begin) + len(begin):text.index(end)]


def test_readme_is_short_and_its_table_of_contents_resolves():
    text = read(README)
    assert len(text.encode("utf-8")) <= 15_000, f"README.md is {len(text.encode())} bytes; move detail to docs/"
    toc = re.search(r"^## Contents\n(.*?)^## ", text, flags=re.M | re.S)
    assert toc, "README.md has no '## Contents' section"
    targets = [link[1:] for link in links(toc.group(1)) if link.startswith("#")]
    headings = anchors(text)
    assert targets and set(targets) <= headings, f"TOC links without a heading: {set(targets) - headings}"
    sections = {make_docs.slug(h) for h in re.findall(r"^## (.+)$", text, flags=re.M)} - {"contents"}
    assert sections <= set(targets), f"sections missing from the TOC: {sections - set(targets)}"


@pytest.mark.parametrize("path", [README] + DOCS, ids=lambda p: os.path.relpath(p, ROOT))
def test_relative_links_point_at_files_and_headings_that_exist(path):
    for link in links(read(path)):
        if re.match(r"[a-z]+:", link):
            continue
        file, _, anchor = link.partition("#")
        target = os.path.normpath(os.path.join(os.path.dirname(path), file)) if file else path
        assert os.path.exists(target), f"{link}: no file {os.path.relpath(target, ROOT)}"
        if anchor:
            assert anchor in anchors(read(target)), f"{link}: no heading #{anchor} in {os.path.relpath(target, ROOT)}"


@pytest.mark.parametrize("path", DOCS, ids=lambda p: os.path.relpath(p, ROOT))
def test_every_page_leads_with_the_same_nav_line_naming_every_page(path):
    nav = read(path).split("\n")[2]
    pages = ["../README.md"] + [os.path.basename(p) for p in DOCS]
    assert set(links(nav)) == set(pages), f"{os.path.relpath(path, ROOT)}'s nav line links {links(nav)}, not every page of {pages}"
    assert nav == read(os.path.join(ROOT, "docs", "joint_tracking.md")).split("\n")[2], "the nav lines differ between pages"


def test_images_exist():
    for path in [README] + DOCS:
        for image in re.findall(r"!\[[^\]]*\]\(([^)]+)\)", read(path)):
            assert os.path.exists(os.path.join(os.path.dirname(path), image)), f"{path}: missing image {image}"


def test_quick_start_commands_follow_their_markers():
    text = read(README)
    for marker, tail in (("evaluate", "robot-envs evaluate"), ("test", "python -m pytest -m 'bars and not slow'")):
        after = text.split(f"<!-- quickstart:{marker} -->\n", 1)[1]
        command = after.split("\n")[1]
        assert after.startswith("```\n") and command.startswith("python3 -m venv .venv && .venv/bin/pip install torch==2.13.0")
        assert command.endswith(tail), command


@pytest.mark.parametrize("page", list(make_docs.PAGES))
def test_docstring_part_of_each_env_page_is_what_the_generator_makes(page):
    text = read(os.path.join(ROOT, page))
    expected = make_docs.docstring_markdown(make_docs.PAGES[page])
    assert regions(text, "docstring") == expected, f"{page} is stale: run python scripts/make_docs.py"


def test_result_tables_are_what_readme_tables_makes_from_docs_results():
    results = os.path.join(ROOT, readme_tables.RESULTS_DIR)
    if not os.path.isdir(results):
        pytest.skip("no docs/results/ yet: the tables are the last hand-copied ones (docs/development.md)")
    tables = readme_tables.tables(results)
    assert tables, "docs/results/ holds none of the outputs the tables are made from"
    pages = {p: read(os.path.join(ROOT, p)) for p in readme_tables.PAGES}
    for name, table in tables.items():
        holder = [p for p, text in pages.items() if f"<!-- {name}:begin -->" in text]
        assert len(holder) == 1, f"table {name!r} has no marker in {readme_tables.PAGES}"
        assert regions(pages[holder[0]], name) == table + "\n", \
            f"{holder[0]}: table {name!r} differs from docs/results/; run python scripts/readme_tables.py --write"


def test_fill_tables_writes_each_table_into_the_page_with_its_markers_and_rejects_a_missing_one():
    pages = {"a.md": "x\n<!-- bench:begin -->\nold\n<!-- bench:end -->\ny", "b.md": "<!-- results:begin -->\n<!-- results:end -->"}
    out = readme_tables.fill_tables(pages, {"bench": "| new |", "results": "| r |"})
    assert out == {"a.md": "x\n<!-- bench:begin -->\n| new |\n<!-- bench:end -->\ny", "b.md": "<!-- results:begin -->\n| r |\n<!-- results:end -->"}
    with pytest.raises(ValueError, match="cartesian-bars"):
        readme_tables.fill_tables(pages, {"cartesian-bars": "| b |"})


def test_peg_bench_runs_make_the_peg_bench_table_only_and_a_missing_table_leaves_its_markers_alone(tmp_path):
    split = {"free": {"env_steps": 30, "ratio_env_to_bare": 8.25}, "contact": {"env_steps": 20, "ratio_env_to_bare": 4.5},
             "contact_cost_bare": 1.96}
    run = {"config": {"env_id": "robot_envs/PegInHole-v0", "robot": "panda", "controller": "impedance", "compliance": "rcc",
                      "control_dt": 0.05}, "env_steps_per_s": 106.4, "env_us_per_physics_step": 187.92,
           "bare_us_per_physics_step": 31.0, "ratio_env_to_bare": 6.06, "by_phase": split, "by_touch": split}
    (tmp_path / "bench_peg_1").mkdir()
    (tmp_path / "bench_peg_1" / "bench.json").write_text(json.dumps(run))
    made = readme_tables.tables(str(tmp_path))
    assert set(made) == {"peg-bench"}, "a PegInHole run is in no other bench table"
    assert made["peg-bench"].splitlines()[-1] == "| bench_peg_1 | rcc | `impedance` | 106 | 187.9 | 31.0 | 6.06× | 8.25× | 4.50× | 1.96× |"
    page = "x\n<!-- peg-bench:begin -->\nold\n<!-- peg-bench:end -->\n<!-- peg-press:begin -->\n*Not yet run.*\n<!-- peg-press:end -->\n"
    out = readme_tables.fill_tables({"p.md": page}, made)["p.md"]
    assert made["peg-bench"] in out and "old" not in out and "<!-- peg-press:begin -->\n*Not yet run.*\n<!-- peg-press:end -->" in out


def test_merge_replaces_the_rows_and_episodes_of_the_cases_a_partial_run_holds(tmp_path):
    runs, root = tmp_path / "runs" / "evaluate" / "visual", tmp_path / "repo" / "docs" / "results" / "evaluate" / "visual"
    header = ["controller", "case", "seed"]

    def write(folder, rows, episodes):
        folder.mkdir(parents=True)
        (folder / "results.json").write_text(json.dumps({"config": {"cases": sorted({r["case"] for r in rows})}, "rows": rows}))
        (folder / "episodes.csv").write_text("\r\n".join(",".join(map(str, e)) for e in [header] + episodes) + "\r\n")

    write(root, [{"case": c, "controller": "pbvs", "x": 0} for c in ("a", "b", "c")],
          [["pbvs", c, s] for c in ("a", "b", "c") for s in (100, 101)])
    # The partial run's cases in another order than the full grid's: each lands in its own place.
    write(runs, [{"case": "c", "controller": "pbvs", "x": 1}, {"case": "a", "controller": "pbvs", "x": 1}],
          [["ibvs", c, s] for c in ("c", "a") for s in (100, 101)])
    assert readme_tables.merge(str(tmp_path / "runs"), str(tmp_path / "repo")) == [os.path.join("docs", "results", "evaluate", "visual")]
    data = json.loads((root / "results.json").read_text())
    assert [(r["case"], r["x"]) for r in data["rows"]] == [("a", 1), ("b", 0), ("c", 1)]
    assert data["merged"][0]["cases"] == ["a", "c"] and data["config"]["cases"] == ["a", "b", "c"]
    assert (root / "episodes.csv").read_text().splitlines()[1:] == [f"{'pbvs' if c == 'b' else 'ibvs'},{c},{s}" for c in "abc" for s in (100, 101)]
    with pytest.raises(FileNotFoundError, match="nothing to merge"):
        readme_tables.merge(str(tmp_path / "nothing"), str(tmp_path / "repo"))


def test_collect_copies_the_outputs_the_tables_need_and_replaces_the_bench_set(tmp_path):
    runs, root = tmp_path / "runs", tmp_path / "repo"
    for rel in readme_tables.DATA + ("bench_1/bench.json", "evaluate/error_vs_time.png", "evaluate/results.csv"):
        (runs / rel).parent.mkdir(parents=True, exist_ok=True)
        (runs / rel).write_text(rel)
    (root / "docs" / "results" / "bench_9").mkdir(parents=True)
    copied = readme_tables.collect(str(runs), str(root))
    assert sorted(copied) == sorted([os.path.join("docs", "results", r) for r in readme_tables.DATA + ("bench_1/bench.json",)]
                                    + ["docs/error_vs_time.png"])
    assert (root / "docs" / "results" / "evaluate" / "cartesian" / "episodes.csv").read_text() == "evaluate/cartesian/episodes.csv"
    assert not (root / "docs" / "results" / "bench_9").exists() and not (root / "docs" / "results" / "evaluate" / "results.csv").exists()
    with pytest.raises(FileNotFoundError, match="nothing to collect"):
        readme_tables.collect(str(tmp_path / "empty"), str(root))


def _arguments_table(doc: str) -> dict[str, str]:
    """kwarg -> default text, from the docstring's '## Arguments' table (a row may name several kwargs)."""
    section = re.search(r"^## Arguments\n(.*?)(?=^## |\Z)", doc, flags=re.M | re.S).group(1)
    out = {}
    for row in re.findall(r"^\|(.+)\|\s*$", section, flags=re.M)[2:]:
        names, default = [c.strip() for c in row.split("|")[:2]]
        names = [n.strip().strip("`") for n in names.split(",")]
        defaults = [d.strip().strip("`") for d in default.split(",")] if len(names) > 1 else [default.strip("`")]
        assert len(defaults) == len(names), f"row {row!r}: one default per kwarg"
        out.update(zip(names, defaults))
    return out


@pytest.mark.parametrize("entry_point", list(make_docs.PAGES.values()), ids=lambda e: e.rpartition(":")[2])
def test_every_env_kwarg_is_in_its_arguments_table_with_the_signatures_default(entry_point):
    module, _, name = entry_point.partition(":")
    cls = getattr(importlib.import_module(module), name)
    table = _arguments_table(inspect.cleandoc(cls.__doc__))
    params = {p.name: p.default for p in inspect.signature(cls.__init__).parameters.values() if p.name != "self"}
    assert set(table) == set(params), f"missing: {set(params) - set(table)}; not kwargs: {set(table) - set(params)}"
    for kwarg, default in params.items():
        assert ast.literal_eval(table[kwarg]) == default, f"{name}({kwarg}=...): table says {table[kwarg]}, signature {default!r}"


@pytest.mark.bars
def test_the_examples_in_the_readme_and_docs_run():
    blocks = [(os.path.relpath(p, ROOT), b) for p in [README] + DOCS for b in re.findall(r"^```python\n(.*?)^```", read(p), flags=re.M | re.S)]
    assert len(blocks) >= 4
    code = ("import json, sys, traceback\nfailed = []\n"
            f"for where, block in json.loads({json.dumps(json.dumps(blocks))}):\n"
            "    try:\n        exec(compile(block, where, 'exec'), {'__name__': '__example__'})\n"
            "    except Exception:\n        failed.append(where + ':\\n' + traceback.format_exc())\n"
            "sys.exit('\\n'.join(failed) or None)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=900, cwd=ROOT)
    assert out.returncode == 0, out.stderr


def test_gymnasium_conventions_the_readme_states():
    code = (
        "import gymnasium\n"
        "try:\n    gymnasium.make('robot_envs/JointTracking-v0')\n    raise SystemExit('made without import')\n"
        "except gymnasium.error.NamespaceNotFound as e:\n    assert 'Namespace robot_envs not found' in str(e), e\n"
        "env = gymnasium.make('robot_envs:robot_envs/JointTracking-v0')\n"
        "import robot_envs\n"
        "gymnasium.register_envs(robot_envs)\n"
        "assert gymnasium.make('robot_envs/CartesianTracking-v0').spec.id == 'robot_envs/CartesianTracking-v0'\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=900, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    text = read(README)
    assert "NamespaceNotFound" in text and 'gymnasium.make("robot_envs:robot_envs/JointTracking-v0")' in text
    assert "gymnasium.register_envs(robot_envs)" in text


def test_visual_bench_runs_make_the_visual_bench_table_only(tmp_path):
    def features(rate, us, ratio):
        profile = {"steps": 200, "us_per_step": 1e6 / rate, "physics_us": 0.0 if us is None else 4000.0, "render_us": 0.0,
                   "detection_us": 0.0, "pnp_us": 100.0, "controller_us": 150.0}
        profile["other_us"] = profile["us_per_step"] - sum(v for k, v in profile.items() if k.endswith("_us"))
        return {"env_steps_per_s": rate, "profile": profile,
                **({} if us is None else {"env_us_per_physics_step": us, "ratio_env_to_bare": ratio})}

    run = {"config": {"env_id": "robot_envs/VisualServo-v0", "robot": "panda", "controller": "ibvs_mean", "control_dt": 0.04},
           "mounts": {"eye_in_hand": {"exact": features(176.0, 142.0, 13.0), "image": features(155.0, 161.3, 14.8),
                                      "image_to_exact": 155.0 / 176.0, "bare_us_per_physics_step": 10.9},
                      "free": {"exact": features(2048.0, None, None), "image": features(326.0, None, None),
                               "image_to_exact": 326.0 / 2048.0, "bare_us_per_physics_step": None}}}
    (tmp_path / "bench_visual_1").mkdir()
    (tmp_path / "bench_visual_1" / "bench.json").write_text(json.dumps(run))
    made = readme_tables.tables(str(tmp_path))
    assert set(made) == {"visual-bench"}, "a VisualServo run is in no other bench table"
    lines = made["visual-bench"].splitlines()
    assert lines[2] == "| bench_visual_1 | eye_in_hand | 176 | 155 | 88 % | 142.0 / 161.3 / 10.9 | 13.0× | 14.8× |"
    assert lines[3] == "| bench_visual_1 | free | 2048 | 326 | 16 % | no physics (kinematic camera) | – | – |"
    assert lines[-1].startswith("| free | image | 3067 | – | – | – | 100 (3 %) | 150 (5 %) |")
