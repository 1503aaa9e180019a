"""``benchmarks/results/INDEX.md`` and ``docs/results_index.md`` are what ``python -m benchmarks.index`` writes: a
result file added without regenerating the index fails here."""

from benchmarks import index


def test_the_committed_results_index_is_the_generated_one():
    for path, text in index.outputs().items():
        assert path.read_text() == text, f"{path.name} is stale: run python -m benchmarks.index"


def test_a_new_result_file_joins_its_study_and_variant(tmp_path):
    (tmp_path / "defaults_suite_new_setting.json").write_text('{"all_passed": true}')
    (tmp_path / "defaults_suite_new_setting_runs.jsonl").write_text("{}\n")
    (group,) = index.groups(tmp_path)
    assert (group.study, group.variant, len(group.files)) == ("defaults_suite", "new_setting", 2)
    assert index.headline(group.json()) == "all_passed=yes"
    assert index.command(group, {})[0] == "python -m benchmarks.defaults_suite --variant new_setting"
