"""The input layer (toolkit/inputs.py) and what reads through it: scenario files, --set values,
records' meta. Wrong types, sizes, depths, integer ranges and duplicate keys give one line,
never a traceback; the law set to itself or changed keeps what the user set.
"""

from __future__ import annotations

import json
import sys

import numpy as np
import pytest
from inprocess import scorbot_here

from toolkit.errors import InputError
from toolkit.inputs import MAX_DEPTH, MAX_INT, load_json, load_toml, parse_set_value
from toolkit.scenario import Scenario, paper_scenario

CLI = [sys.executable, "-m", "toolkit.cli"]
DEEP = "[" * 5000 + "]" * 5000
BIG = "1" * 401


def scorbot(*args, cwd=None):
    return scorbot_here(args, cwd=cwd)  # in this process: tests/inprocess.py


def one_line(res, status, *needles):
    assert res.returncode == status, f"exit {res.returncode} (expected {status}), stderr: {res.stderr}"
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1, f"expected exactly one line on stderr, got: {res.stderr!r}"
    assert "Traceback" not in res.stderr
    for n in needles:
        assert n in lines[0], f"{n!r} not in {lines[0]!r}"
    return lines[0]


# -- the layer itself ----------------------------------------------------------------------------


@pytest.mark.parametrize(
    "text, needle",
    [
        (DEEP, "nested 5000 levels deep"),
        ("[" * (MAX_DEPTH + 1) + "]" * (MAX_DEPTH + 1), f"nested {MAX_DEPTH + 1} levels deep"),
        (BIG, "(401 digits) is outside"),
        (str(MAX_INT + 1), "(19 digits) is outside"),
        ('{"a": 1, "a": 2}', "duplicate key 'a'"),
        ('{"b": {"a": 1, "a": 1}}', "duplicate key 'a'"),
        ("1e999", "overflows a double"),
        ("[NaN]", "non-finite number NaN"),
        ("-Infinity", "non-finite number -Infinity"),
        ('{"a": 1', "not valid JSON"),
        ('"' + "x" * 70_000 + '"', "more than the limit of 65536"),
    ],
)
def test_json_refusals(text, needle):
    with pytest.raises(InputError) as exc:
        load_json(text, "t")
    assert needle in str(exc.value), str(exc.value)
    assert "\n" not in str(exc.value)


def test_json_at_the_limits_is_accepted():
    deep = "[" * MAX_DEPTH + "]" * MAX_DEPTH
    assert load_json(deep, "t") is not None, "MAX_DEPTH levels are allowed"
    assert load_json(str(MAX_INT), "t") == MAX_INT
    assert load_json(str(-MAX_INT), "t") == -MAX_INT
    assert load_json(json.dumps({"s": "[" * 40}), "t") == {"s": "[" * 40}, "brackets in strings are not nesting"


@pytest.mark.parametrize(
    "text, needle",
    [
        ("a = " + "[" * 5000 + "]" * 5000, "levels deep"),
        ("a = " + "[" * 40 + "]" * 40, "nested more than the limit of 32"),
        (f"a = {BIG}", "outside"),
        ("a = 1979-05-27", "a date value is not accepted"),
        ("a = nan", "non-finite number nan"),
        ("a = 1\na = 2", "not valid TOML"),
    ],
)
def test_toml_refusals(text, needle):
    with pytest.raises(InputError) as exc:
        load_toml(text, "spec")
    assert needle in str(exc.value), str(exc.value)


def test_set_values():
    assert parse_set_value("3") == 3 and parse_set_value("[1, 2]") == [1, 2]
    assert parse_set_value("bsmc") == "bsmc", "not JSON: the string itself"
    assert parse_set_value("[3,3] 1/s") == "[3,3] 1/s", "a value with its unit stays a string"
    with pytest.raises(InputError, match="5000 levels"):
        parse_set_value(DEEP, "initial.q")


# -- scenarios -------------------------------------------------------------------------------------


@pytest.mark.parametrize("bad", ["bsmc", 3, None, [1, 2], True])
def test_controller_section_of_the_wrong_type(bad):
    d = paper_scenario("bsmc").to_dict()
    d["controller"] = bad
    with pytest.raises(InputError, match="scenario controller must be an object"):
        Scenario.from_dict(d)


@pytest.mark.parametrize("bad", [["bsmc"], {"value": "x"}, 3, None])
def test_controller_name_of_the_wrong_type(bad):
    d = paper_scenario("bsmc").to_dict()
    d["controller"]["name"] = {"value": bad}
    with pytest.raises(InputError, match="controller.name must be one of"):
        Scenario.from_dict(d)
    with pytest.raises(InputError, match="controller.name must be one of"):
        paper_scenario("bsmc").set("controller.name", bad)


@pytest.mark.parametrize("bad", [["bsmc"], 3, None, {"value": "bsmc"}])
def test_paper_scenario_of_a_name_of_the_wrong_type(bad):  # a study's [base] or [grid] law
    with pytest.raises(InputError, match="controller.name must be one of"):
        paper_scenario(bad)


def test_missing_variant_takes_the_default_as_every_key_does():
    for name, key, default in (("bsmc", "reading", "printed"), ("smc", "form", "consistent")):
        d = paper_scenario(name).to_dict()
        del d["controller"][key]
        assert Scenario.from_dict(d).variant.value == default, f"{name} without controller.{key}"
    d = paper_scenario("bsmc").to_dict()
    del d["controller"]
    assert Scenario.from_dict(d) == paper_scenario("bsmc"), "no controller section: the paper's BSMC"


def test_a_value_list_with_its_unit():
    sc = paper_scenario("bsmc").with_changes(["controller.varsigma=[3,2] 1/s"])
    assert sc.flat()["controller.varsigma"] == [3.0, 2.0]
    with pytest.raises(InputError, match="unit 'rad' given, the key's unit is '1/s'"):
        paper_scenario("bsmc").with_changes(["controller.varsigma=[3,2] rad"])


def test_law_set_to_itself_keeps_its_parameters():
    sc = paper_scenario("bsmc").set("controller.c", [10, 10]).set("controller.reading", "consistent")
    same = sc.set("controller.name", "bsmc")
    assert same == sc, "the law set to itself must keep c and the reading"
    assert same.flat()["controller.c"] == [10.0, 10.0]


def test_law_changed_keeps_what_it_shares():
    sc = paper_scenario("bsmc").set("controller.c", [10, 10])
    smc = sc.set("controller.name", "smc")
    assert smc.flat()["controller.c"] == [10.0, 10.0], "smc shares c: kept"
    assert smc.controller.c[0].source == "choice: user (--set controller.c)", "its provenance is kept"
    assert smc.flat()["controller.k"] == paper_scenario("smc").flat()["controller.k"], "k: smc's default"
    plain = paper_scenario("bsmc").set("controller.name", "smc")
    assert plain.controller == paper_scenario("smc").controller, "nothing set: smc's own defaults"
    assert plain.variant.value == "consistent", "nothing set: smc's default form"


def test_law_changed_refuses_what_it_cannot_take():
    with pytest.raises(InputError, match="sets controller.c for bsmc, which pd does not take"):
        paper_scenario("bsmc").set("controller.c", [10, 10]).set("controller.name", "pd")
    with pytest.raises(InputError, match="controller.reading=consistent for bsmc, which smc does not take"):
        paper_scenario("bsmc").set("controller.reading", "consistent").set("controller.name", "smc")
    kept = paper_scenario("smc").set("controller.form", "printed").set("controller.name", "ftsmc")
    assert kept.variant.value == "printed", "smc and ftsmc share the form key and its values"


def test_duplicate_key_in_a_scenario_file():
    text = paper_scenario("bsmc").to_json().replace('"period": {', '"period": {"value": 0.002}, "period": {', 1)
    with pytest.raises(InputError, match="duplicate key 'period'"):
        Scenario.from_json(text)


def test_another_urdf_drops_the_recorded_sha():
    sc = paper_scenario("bsmc").set("robot.sha256", "ab" * 32)
    assert sc.set("robot.urdf", "other.urdf").robot.sha256 is None
    assert sc.set("robot.urdf", "bundled").robot.sha256.value == "ab" * 32, "the same file: its SHA is still checked"


# -- the command line ------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("scen")
    base = paper_scenario("bsmc").set("controller.c", [10, 10]).to_dict()
    out = {"c10": base}
    out["ctrl_str"] = {**base, "controller": "bsmc"}
    out["ctrl_num"] = {**base, "controller": 7}
    out["name_list"] = {**base, "controller": {**base["controller"], "name": {"value": ["bsmc"]}}}
    out["big"] = {**base, "period": {"value": int(BIG), "unit": "s"}}
    paths = {}
    for k, v in out.items():
        paths[k] = d / f"{k}.json"
        paths[k].write_text(json.dumps(v))
    paths["deep"] = d / "deep.json"
    paths["deep"].write_text('{"schema_version": 1, "initial": ' + DEEP + "}")
    paths["dup"] = d / "dup.json"
    paths["dup"].write_text(json.dumps(base)[:-1] + ', "duration": {"value": 1, "unit": "s"}}')
    paths["list"] = d / "list.json"
    paths["list"].write_text("[1, 2]")
    return paths


@pytest.mark.parametrize(
    "name, needle",
    [
        ("ctrl_str", "scenario controller must be an object"),
        ("ctrl_num", "scenario controller must be an object"),
        ("name_list", "controller.name must be one of"),
        ("big", "(401 digits) is outside"),
        ("deep", "nested 5001 levels deep"),
        ("dup", "duplicate key 'duration'"),
        ("list", "a scenario must be a JSON object"),
    ],
)
def test_cli_scenario_file_refusals(files, name, needle):
    one_line(scorbot("scenario", "--scenario", str(files[name]), "--json"), 2, needle)


@pytest.mark.parametrize(
    "value, needle",
    [
        ('controller.name=["bsmc"]', "controller.name must be one of"),
        (f"controller.varsigma={BIG}", "(401 digits) is outside"),
        (f"initial.q={DEEP}", "nested 5000 levels deep"),
        ('plant.friction.Fs={"a": 1, "a": 2}', "duplicate key 'a'"),
        ("controller.name=7", "controller.name must be one of"),
    ],
)
def test_cli_set_refusals(value, needle):
    one_line(scorbot("scenario", "--set", value, "--json"), 2, needle)


def _flat(res) -> dict:
    assert res.returncode == 0, res.stderr
    return Scenario.from_dict(json.loads(res.stdout)).flat()


def test_cli_law_set_to_itself_and_changed(files):
    f = str(files["c10"])
    assert _flat(scorbot("scenario", "--scenario", f, "--set", "controller.name=bsmc", "--json"))["controller.c"] == [
        10.0,
        10.0,
    ], "--set controller.name=bsmc on a bsmc file with c = [10, 10] must keep c"
    assert _flat(scorbot("scenario", "--scenario", f, "--controller", "smc", "--json"))["controller.c"] == [10.0, 10.0]
    one_line(scorbot("scenario", "--scenario", f, "--controller", "pd", "--json"), 2, "which pd does not take")


def test_cli_varsigma_list_with_unit():
    flat = _flat(scorbot("scenario", "--set", "controller.varsigma=[3,3] 1/s", "--json"))
    assert flat["controller.varsigma"] == [3.0, 3.0]


def test_cli_recorded_scenario_with_another_urdf(tmp_path):
    from toolkit.robots import example_robot_data_urdf

    rec = tmp_path / "a.npz"
    res = scorbot("simulate", "--controller", "pd", "--duration", "0.05", "--out", str(rec))
    assert res.returncode == 0, res.stderr
    js = tmp_path / "a.json"
    res = scorbot("inspect", str(rec), "--scenario", "--json")
    assert res.returncode == 0, res.stderr
    js.write_text(res.stdout)
    assert json.loads(res.stdout)["robot"]["sha256"]["value"], "the record holds the URDF's SHA-256"
    urdf = str(example_robot_data_urdf("double_pendulum"))
    res = scorbot("scenario", "--scenario", str(js), "--urdf", urdf, "--json")
    assert "changed since the run was recorded" not in res.stderr, res.stderr
    assert res.returncode == 0, res.stderr
    assert json.loads(res.stdout)["robot"]["urdf"]["value"] == urdf


def test_cli_record_meta_with_duplicate_keys_and_big_integers(tmp_path):
    rec = tmp_path / "a.npz"
    assert scorbot("simulate", "--controller", "pd", "--duration", "0.05", "--out", str(rec)).returncode == 0
    with np.load(rec, allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files if k != "meta"}
        meta = str(z["meta"])
    for name, text, needle in (
        ("dup", meta[:-1] + ', "steps": 50}', "duplicate key 'steps'"),
        ("big", meta[:-1] + f', "x": {BIG}}}', "(401 digits) is outside"),
    ):
        path = tmp_path / f"{name}.npz"
        np.savez(path, meta=np.array(text), **arrays)
        one_line(scorbot("inspect", str(path)), 2, needle)
        one_line(scorbot("replay", str(path), "--html", str(tmp_path / f"{name}.html")), 2, needle)
    m = json.loads(meta)
    m["scenario"]["controller"]["name"]["value"] = ["pd"]
    path = tmp_path / "listed.npz"
    np.savez(path, meta=np.array(json.dumps(m)), **arrays)
    one_line(scorbot("inspect", str(path), "--scenario", "--json"), 2, "scenario controller.name must be one of")


def _changed(path, value):
    d = paper_scenario("bsmc").to_dict()
    cur = d
    for k in path[:-1]:
        cur = cur[k]
    cur[path[-1]] = value
    return d


@pytest.mark.parametrize(
    "path, value, needle",
    [
        (["schema_version"], 1.0, "scenario schema version 1.0, expected 1"),
        (["robot", "urdf"], {"value": 7}, "robot.urdf must be a string, got 7"),
        (["controller", "c"], {"value": [1, 2], "source": {"a": 1}}, "'source' must be a string"),
        (["controller", "c"], {"value": [1, 2], "source": ["a", 3]}, "'source' must be a string"),
    ],
)
def test_scenario_file_types_found_by_a_hostile_trial(path, value, needle):
    with pytest.raises(InputError) as exc:
        Scenario.from_dict(_changed(path, value))
    assert needle in str(exc.value), str(exc.value)


def test_period_without_its_unit_takes_the_keys_unit():
    sc = Scenario.from_dict(_changed(["period"], {"value": 0.002}))
    assert sc.period.value == 0.002 and sc.period.unit == "s", "as every other key: the unit defaults"
