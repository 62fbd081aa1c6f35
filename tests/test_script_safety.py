"""No value can become code in a generated YADE script (no YADE needed).

The generated script is parsed, never run: its structure (the AST with every constant
masked) must be the same whatever the values, and every line rendered from a value must
hold a literal that evaluates back to exactly that value.
"""

from __future__ import annotations

import ast
import copy
import dataclasses
import decimal
import enum
import fractions
import math
import random
import re
import struct
import subprocess
import sys
import tomllib
from collections import Counter
from importlib import resources
from pathlib import Path

import jinja2
import jinja2.meta
import numpy as np
import pytest

from tests.conftest import annular_config, tiny_config, tiny_data
from yadecal.config import ConfigError, load_config, parse_config
from yadecal.sim.cells import cell_values
from yadecal.sim.log_columns import FORCE_LOG_COLUMNS, force_log_columns
from yadecal.sim.scripts import (
    SHEAR_TEMPLATE,
    Protocol,
    _environment,
    python_literal,
    render_shear_script,
)

HOSTILE = [
    "yade'); import os; os.system('touch /tmp/pwned'); ('",
    'yade"); import os; os.system("touch /tmp/pwned"); ("',
    "__import__('os').system('touch /tmp/pwned')",
    "x\nimport os\nos.system('touch /tmp/pwned')\n",
    "x\r\nimport os\rimport sys",
    "'''\nimport os\n'''",
    '"""\nimport os\n"""',
    "\\",
    "ends in a backslash \\",
    "\\'; import os #",
    "\\\n__import__('os')",
    "{{ 7 * 7 }}",
    "{{ protocol.servo_gain | py }}",
    "{% for i in range(3) %}import os\n{% endfor %}",
    "{# a jinja comment #}{% raw %}",
    "\u2028import os\u2029import sys\x85import shutil",
    "\x00import os",
    "\x0b\x0c\x1bimport os",
    "# comment\nimport os",
    "\N{RIGHT-TO-LEFT OVERRIDE}os.system('touch /tmp/pwned')",
    "f'{__import__(\"os\").system(\"touch /tmp/pwned\")}'",
    "\ud800 lone surrogate",
    "",
    " ",
    "é ü 漢字 \U0001f600",
]

CELL_PART = "cell_rectangular.py.j2"  # the part each rendering below imports
TEMPLATE_TEXT = "".join(resources.files("yadecal.templates").joinpath(name).read_text()
                        for name in (SHEAR_TEMPLATE, CELL_PART))
# `{{ cell.NAME() }}`: where the shared template renders a macro of the cell's part
CELL_CALL = re.compile(r"^\s*cell\.\w+\(\)\s*$")
# Switches the renderer sets, not values: which blocks render (the Jenike procedure's, the
# lower half's own height)
SWITCHES = {"jenike_procedure", "cell_template", "grooves"}
# `NAME = {{ expression | py }}` lines: the values the script takes from its inputs.
RENDERED = dict(
    re.findall(r"^([A-Z][A-Z0-9_]*) = \{\{\s*(.*?)\s*\|\s*py\s*\}\}", TEMPLATE_TEXT, re.M)
)
# The names only the Jenike procedure's scripts assign (inside `{% if jenike_procedure %}`).
JENIKE_BLOCK = r"\{%-? if jenike_procedure %\}(.*?)\{%-? (?:else|endif) %\}"
JENIKE_ONLY = {
    name
    for block in re.findall(JENIKE_BLOCK, TEMPLATE_TEXT, re.S)
    for name in re.findall(r"^([A-Z][A-Z0-9_]*) = \{\{", block, re.M)
}
# Rendered from the config only when box.lower_height is set (tested as None, a switch), and
# with walls.groove_* (tested as none)
LOWER_HEIGHT_ONLY = {"HALF", "GROOVE_DEPTH", "GROOVE_TEETH"}
# The scripts are checked with the preparation that renders every block of its own: tamping
# fills in layers and loads the lid.
TAMPED = {"method": "tamp", "tamp_stress": 5e3}
PROCEDURES = {"direct": {}, "jenike": {"procedure": "jenike", "preshear_normal_stress": 4e4}}
PLUVIATED = {"method": "pluviate", "drop_height": 0.05}

ROOT = Path(__file__).resolve().parent.parent


def _procedure_config(procedure: str):
    return tiny_config(shear=PROCEDURES[procedure], preparation=TAMPED)


def _masked(tree: ast.AST) -> str:
    """The AST with every constant's value replaced: structure only."""

    class Mask(ast.NodeTransformer):
        def visit_Constant(self, node):
            return ast.Constant(value=None)

    return ast.dump(Mask().visit(copy.deepcopy(tree)))


def _node_types(tree: ast.AST) -> Counter:
    return Counter(type(node).__name__ for node in ast.walk(tree))


def _assignments(tree: ast.Module) -> dict[str, ast.expr]:
    """Top-level `NAME = value` statements of a module."""
    found = {}
    for statement in tree.body:
        if isinstance(statement, ast.Assign) and len(statement.targets) == 1:
            target = statement.targets[0]
            if isinstance(target, ast.Name):
                found.setdefault(target.id, statement.value)
    return found


def _parse(script: str) -> ast.Module:
    compile(script, "shear.py", "exec")  # catches what ast.parse lets through
    return ast.parse(script)


class _Everything:
    """A context object whose every attribute is the same value, but for `switches`."""

    def __init__(self, value, switches=None):
        self._value, self._switches = value, switches or {}

    def __getattr__(self, name):
        if name.startswith("__"):
            raise AttributeError(name)
        return self._switches.get(name, self._value)


def _template_context(value, jenike: bool) -> dict:
    """Every variable of the template, each leaf (attribute, plain variable or item of the
    list of log columns) set to value; `jenike`, the switch between the procedures' blocks,
    set as the renderer sets it. `mode`, set to value too, is no mode the template knows: it
    renders every block, as a test script has them."""
    env = _environment()
    names = jinja2.meta.find_undeclared_variables(env.parse(TEMPLATE_TEXT)) - SWITCHES
    # box.lower_height tested as None (a switch of the HALF line); preparation.method as
    # TAMPED's
    switches = {"box": {"lower_height": None}, "preparation": {"method": "tamp"}}
    return {
        name: _Everything(value, switches.get(name)) if re.search(rf"\b{name}\.", TEMPLATE_TEXT)
        else value
        for name in names
    } | {"jenike_procedure": jenike, "cell_template": CELL_PART, "grooves": None,
         "log_columns": [value] * len(FORCE_LOG_COLUMNS)}


def _rendered_value(name: str, value):
    """What `NAME = ...` holds when every leaf of the context is value."""
    return [value] * len(FORCE_LOG_COLUMNS) if name == "LOG_COLUMNS" else value


def _render_template(context: dict) -> str:
    return _environment().get_template(SHEAR_TEMPLATE).render(**context)


@pytest.fixture(scope="module", params=sorted(PROCEDURES))
def benign(request):
    config = _procedure_config(request.param)
    script = render_shear_script(config, 2e4, 1)
    return config, script, _parse(script)


def test_template_renders_every_value_through_the_py_filter():
    expressions = [found for found in re.findall(r"\{\{(.*?)\}\}", TEMPLATE_TEXT, re.S)
                   if not CELL_CALL.match(found)]
    assert expressions
    for expression in expressions:
        assert re.search(r"\|\s*py\s*$", expression), expression
    # Every `{{ }}` but the version in the header comment is one `NAME = ...` line.
    assert len(RENDERED) == len(expressions) - 1
    assert {"PRESHEARED_FILE", "PRESHEAR_TOLERANCE"} <= JENIKE_ONLY < set(RENDERED)
    assert {"MODE", "SAMPLE_FILE", "SEED", "LENGTH", "YOUNG", "NORMAL_STRESS"} <= set(RENDERED)


def test_benign_script_assigns_a_literal_to_every_rendered_name(benign):
    config, _, tree = benign
    values = {name: ast.literal_eval(node) for name, node in _assignments(tree).items()
              if name in set(RENDERED) - LOWER_HEIGHT_ONLY}
    jenike = config.shear.procedure == "jenike"
    assert set(values) == set(RENDERED) - LOWER_HEIGHT_ONLY - (set() if jenike else JENIKE_ONLY)
    assert values["LENGTH"] == config.box.length
    assert values["COUNT"] == config.particles.count
    assert values["FRICTION_RAD"] == math.radians(config.material.friction_deg)
    assert values["NORMAL_STRESS"] == 2e4
    assert values["SEED"] == 1
    assert values["MODE"] == "test"


@pytest.mark.parametrize("hostile", HOSTILE, ids=range(len(HOSTILE)))
def test_hostile_value_everywhere_stays_a_string_constant(benign, hostile):
    """Every variable and attribute the template reads set to a hostile string at once."""
    config, _, benign_tree = benign
    jenike = config.shear.procedure == "jenike"
    script = _render_template(_template_context(hostile, jenike))
    tree = _parse(script)
    assert _masked(tree) == _masked(benign_tree)
    assert _node_types(tree) == _node_types(benign_tree)
    assignments = _assignments(tree)
    for name in set(RENDERED) - LOWER_HEIGHT_ONLY - (set() if jenike else JENIKE_ONLY):
        assert ast.literal_eval(assignments[name]) == _rendered_value(name, hostile), name
    assert script.splitlines()[0].startswith("# ")  # the version stayed inside its comment


# The values each mode's script holds: a preparation no normal stress and no setting of
# the consolidation or the shear; a consolidation none of the shear; a pre-shear none of the
# test's (cohesion, when to stop).
PREPARE_PROTOCOL = {"settle_damping", "settle_energy_ratio", "settle_max_steps", "cloud_packing",
                    "min_cloud_packing", "check_every", "servo_tune_every", "explosion_factor"}
TAMP_PROTOCOL = {"consolidate_rel_tol", "consolidate_unbalanced", "consolidate_max_steps",
                 "consolidate_max_speed", "servo_gain", "servo_integral_steps"}
MODE_LACKS = {
    "prepare": {"NORMAL_STRESS", "FRICTION_RAD", "CONSOLIDATION_FRICTION_RAD", "NORMAL_COHESION",
                "SHEAR_COHESION", "VELOCITY", "LOG_POINTS", "STOP_AFTER_PEAK", "PEAK_DROP",
                "PEAK_DROP_TRAVEL", "CONSOLIDATED_FILE", "OWN_SAMPLE", "LOG_COLUMNS"},
    "consolidate": {"FRICTION_RAD", "PREPARATION_FRICTION_RAD", "NORMAL_COHESION",
                    "SHEAR_COHESION", "VELOCITY", "LOG_POINTS", "STOP_AFTER_PEAK", "PEAK_DROP",
                    "PEAK_DROP_TRAVEL", "OWN_SAMPLE", "SHEAR_MAX_SPEED"},
    "preshear": {"PREPARATION_FRICTION_RAD", "NORMAL_COHESION", "SHEAR_COHESION",
                 "STOP_AFTER_PEAK", "PEAK_DROP", "PEAK_DROP_TRAVEL", "OWN_SAMPLE"},
    "test": set(),
}


def _modes(procedure: str) -> list[str]:
    return ["test", "prepare", "consolidate"] + (["preshear"] if procedure == "jenike" else [])


@pytest.mark.parametrize("procedure", sorted(PROCEDURES))
def test_each_mode_holds_only_the_values_of_its_phases(procedure):
    config = _procedure_config(procedure)
    for mode in _modes(procedure):
        stress = None if mode == "prepare" else 2e4
        names = set(_assignments(_parse(render_shear_script(config, stress, 1, mode=mode))))
        assert not names & MODE_LACKS[mode], mode
        assert {"MODE", "SAMPLE_FILE", "SEED", "LENGTH", "YOUNG", "TRAVEL"} <= names, mode
        protocol = {f.name for f in dataclasses.fields(Protocol) if f.name.upper() in names}
        if mode == "prepare":  # and the lid's servo, which tamps the layers
            assert protocol == PREPARE_PROTOCOL | TAMP_PROTOCOL
        elif mode != "consolidate":
            assert protocol == {f.name for f in dataclasses.fields(Protocol)}, mode


def test_only_a_preparation_goes_without_a_normal_stress():
    render_shear_script(tiny_config(), None, 1, mode="prepare")
    with pytest.raises(ValueError, match="needs a normal stress"):
        render_shear_script(tiny_config(), None, 1, mode="consolidate")


@pytest.mark.parametrize("hostile", HOSTILE, ids=range(len(HOSTILE)))
def test_hostile_sample_file_and_protocol_through_render_shear_script(benign, hostile):
    config, _, _ = benign
    protocol = Protocol(**{f.name: hostile for f in dataclasses.fields(Protocol)})
    for mode in _modes(config.shear.procedure):
        benign_tree = _parse(render_shear_script(config, 2e4, 1, mode=mode))
        script = render_shear_script(
            config, 2e4, 1, mode=mode, sample_file=hostile, protocol=protocol
        )
        tree = _parse(script)
        assert _masked(tree) == _masked(benign_tree)
        assert _node_types(tree) == _node_types(benign_tree)
        assignments = _assignments(tree)
        assert ast.literal_eval(assignments["SAMPLE_FILE"]) == hostile
        assert ast.literal_eval(assignments["MODE"]) == mode
        for f in dataclasses.fields(Protocol):
            if f.name.upper() in assignments:
                assert ast.literal_eval(assignments[f.name.upper()]) == hostile


@pytest.mark.parametrize("hostile", HOSTILE[:6] + ["preshear"])
def test_hostile_mode_is_refused(hostile):
    """"preshear" is a mode of the Jenike procedure's scripts only."""
    with pytest.raises(ValueError, match="unknown script mode"):
        render_shear_script(tiny_config(), 2e4, 1, mode=hostile)


def _config_leaves() -> list[tuple[str, str, object]]:
    """(section, key, value) of every key of the tiny config, defaults included."""
    return [
        (section, key, value)
        for section, table in tiny_config().to_dict().items()
        for key, value in table.items()
    ]


@pytest.mark.parametrize("hostile", HOSTILE[:4] + HOSTILE[15:17], ids=range(6))
def test_parse_config_refuses_hostile_strings_in_number_keys(hostile):
    number_keys = [(s, k) for s, k, v in _config_leaves() if not isinstance(v, str)]
    assert len(number_keys) > 20
    for section, key in number_keys:
        data = tiny_data()
        data.setdefault(section, {})[key] = hostile
        with pytest.raises(ConfigError) as caught:
            parse_config(data, "hostile.toml")
        assert caught.value.key == f"{section}.{key}"
        data[section][key] = [hostile]
        with pytest.raises(ConfigError):
            parse_config(data, "hostile.toml")


@pytest.mark.parametrize("hostile", HOSTILE, ids=range(len(HOSTILE)))
def test_hostile_strings_parse_config_accepts_never_reach_the_script(benign, hostile):
    benign_config, benign_script, _ = benign
    data = tiny_data()
    data["shear"].update(PROCEDURES[benign_config.shear.procedure])
    data["preparation"] = TAMPED
    data["executor"] = {"kind": "dask", "address": hostile}
    with pytest.raises(ConfigError) as caught:  # an address is parsed: host and port
        parse_config(data, source=hostile)
    assert caught.value.key == "executor.address"
    del data["executor"]
    data["yade"] = {"executable": hostile}
    config = parse_config(data, source=hostile)
    assert config.yade.executable == hostile
    script = render_shear_script(config, 2e4, 1)
    assert script == benign_script
    for mode in ("test", "prepare"):
        _parse(render_shear_script(config, 2e4, 1, mode=mode))


def test_strings_allowed_in_config_are_either_unrendered_or_choices():
    """Config strings are yade.executable (not rendered), parsed executor values and
    choices."""
    data = tiny_data()
    data["target"] = {"phi_deg": 30, "c_pa": 0, "phi_tol_deg": 1, "c_tol_pa": 100,
                      "strength": HOSTILE[0]}
    with pytest.raises(ConfigError) as caught:
        parse_config(data, "hostile.toml")
    assert caught.value.key == "target.strength"
    for section, key in (("calibration", "method"), ("executor", "kind"), ("shear", "procedure")):
        data = tiny_data()
        data.setdefault(section, {})[key] = HOSTILE[0]
        with pytest.raises(ConfigError) as caught:
            parse_config(data, "hostile.toml")
        assert caught.value.key == f"{section}.{key}"


# python_literal itself


def _random_floats(count: int) -> list[float]:
    rng = random.Random(20240601)
    values = []
    while len(values) < count:
        value = struct.unpack("<d", rng.getrandbits(64).to_bytes(8, "little"))[0]
        if math.isfinite(value):
            values.append(value)
    values += [rng.uniform(-1e6, 1e6) for _ in range(count)]
    return values


SPECIAL_FLOATS = [0.0, -0.0, 1e-300, -1e-300, 5e-324, -5e-324, 2.2250738585072014e-308,
                  1.7976931348623157e308, -1.7976931348623157e308, 0.1, 1 / 3, 2e4, 1e22]


def test_floats_round_trip_exactly():
    values = SPECIAL_FLOATS + _random_floats(2000)
    for value in values:
        text = python_literal(value)
        back = ast.literal_eval(text)
        assert type(back) is float, text
        assert struct.pack("<d", back) == struct.pack("<d", value), text  # -0.0 included
    assert ast.literal_eval(python_literal(values)) == values


@pytest.mark.parametrize(
    "value",
    [0, 1, -1, 7, 2**63, -(2**63) - 1, 10**40, True, False, None, "", "plain",
     [], [1, 2.5, "x", None, True], [[1, [2, [3.0, []]]], ["a"]], [-0.0, 5e-324]] + HOSTILE,
)
def test_plain_values_round_trip_with_their_types(value):
    back = ast.literal_eval(python_literal(value))
    assert back == value
    assert type(back) is type(value)
    if isinstance(value, list):
        assert repr(back) == repr(value)


def test_tuples_become_lists():
    assert ast.literal_eval(python_literal((1.5, (2, "a")))) == [1.5, [2, "a"]]


class _Colour(enum.IntEnum):
    RED = 1


class _EvilStr(str):
    def __repr__(self):
        return "__import__('os').system('touch /tmp/pwned')"


class _EvilFloat(float):
    def __repr__(self):
        return "__import__('os').system('touch /tmp/pwned')"


@pytest.mark.parametrize(
    ("value", "plain"),
    [(np.float64(0.1), 0.1), (np.float64(-0.0), -0.0), (_EvilFloat(2.5), 2.5),
     (_Colour.RED, 1), (_EvilStr("x"), "x"), ([np.float64(1e-300)], [1e-300])],
)
def test_subclasses_of_plain_types_render_as_the_plain_value(value, plain):
    """numpy scalars, IntEnums, str subclasses: their own repr would be code."""
    text = python_literal(value)
    tree = ast.parse(text, mode="eval")
    assert not any(isinstance(node, ast.Call | ast.Name | ast.Attribute)
                   for node in ast.walk(tree)), text
    assert ast.literal_eval(text) == plain
    assert repr(ast.literal_eval(text)) == repr(plain)


class _Custom:
    def __repr__(self):
        return "1.0"


@pytest.mark.parametrize(
    "value",
    [object(), _Custom(), {"a": 1}, {}, {1, 2}, frozenset(), b"bytes", bytearray(b"x"),
     1j, decimal.Decimal("1.5"), fractions.Fraction(1, 3), np.int64(3), np.bool_(True),
     np.array([1.0]), range(3), print, [1, {"a": 1}], [[b"x"]], (1, {2})],
    ids=lambda value: type(value).__name__,
)
def test_refuses_values_that_are_not_plain_data(value):
    with pytest.raises(TypeError, match="refusing to render"):
        python_literal(value)


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf, np.float64("nan"),
                                   [1.0, [math.inf]]])
def test_refuses_non_finite_numbers(value):
    with pytest.raises(ValueError, match="non-finite"):
        python_literal(value)


def test_non_finite_config_value_cannot_be_rendered():
    config = tiny_config()
    config = dataclasses.replace(config, box=dataclasses.replace(config.box, length=math.nan))
    with pytest.raises(ValueError, match="non-finite"):
        render_shear_script(config, 2e4, 1)
    with pytest.raises(ValueError, match="non-finite"):
        render_shear_script(tiny_config(), math.inf, 1)


# StrictUndefined


def test_the_full_context_renders():
    """The context helper used below is complete: dropping nothing renders fine."""
    _parse(_render_template(_template_context(1.0, jenike=True)))


@pytest.mark.parametrize("name", sorted(_template_context(1.0, jenike=True)))
def test_missing_template_variable_raises(name):
    context = _template_context(1.0, jenike=True)
    del context[name]
    with pytest.raises(jinja2.UndefinedError, match=name):
        _render_template(context)


def test_missing_attribute_raises():
    context = _template_context(1.0, jenike=True)
    context["box"] = dataclasses.make_dataclass("Box", ["length", "width"])(0.01, 0.01)
    with pytest.raises(jinja2.UndefinedError, match="height"):
        _render_template(context)


def _circular(**sections: dict):
    """campaigns/tiny_circular.toml with some keys replaced (None: removed)."""
    data = tomllib.loads((ROOT / "campaigns" / "tiny_circular.toml").read_text())
    for section, values in sections.items():
        data[section] = {k: v for k, v in (data.get(section, {}) | values).items() if v is not None}
    return parse_config(data, "tiny_circular.toml")


def _every_script() -> dict[str, str]:
    """Every mode of the script for the tiny scene, a cohesive and rolling one, a sieve
    table and the Jenike procedure, in each cell kind."""

    configs = {
        "tiny": tiny_config(),
        "bonded": tiny_config(material={"normal_cohesion": 1e5, "shear_cohesion": 1e5,
                                        "rolling_eta": 0.1}),
        "sieve": load_config(ROOT / "campaigns" / "tiny_psd.toml"),
        "jenike": tiny_config(shear={"procedure": "jenike", "preshear_normal_stress": 4e4}),
        "circular": load_config(ROOT / "campaigns" / "tiny_circular.toml"),
        "circular_jenike": _circular(shear={"procedure": "jenike", "preshear_normal_stress": 4e4,
                                            "preshear_displacement": 0.003}),
        "grooved": tiny_config(walls={"groove_pitch": 0.002, "groove_depth": 0.0005}),
        "circular_grooved": _circular(walls={"groove_pitch": 0.002, "groove_depth": 0.0005}),
        "pluviated": tiny_config(preparation=PLUVIATED),
        "tamped": tiny_config(preparation=TAMPED),
        "circular_tamped": _circular(preparation=TAMPED),
        "circular_sieve": _circular(particles={"radius": None, "radius_rel_fuzz": None,
                                               "psd_sizes_m": [0.0016, 0.002, 0.0024],
                                               "psd_passing": [0.0, 0.6, 1.0]}),
        "annular": annular_config(),
        "annular_jenike": annular_config(shear=PROCEDURES["jenike"]),
        "annular_pluviated": annular_config(preparation=PLUVIATED),
        "annular_tamped": annular_config(preparation=TAMPED),
        "annular_sieve": annular_config(particles={"radius": None, "radius_rel_fuzz": None,
                                                   "count": 800,
                                                   "psd_sizes_m": [0.0014, 0.0018, 0.0022],
                                                   "psd_passing": [0.0, 0.6, 1.0]}),
        "annular_bonded": annular_config(material={"normal_cohesion": 1e5,
                                                   "shear_cohesion": 1e5, "rolling_eta": 0.1}),
    }
    scripts = {}
    for name, config in configs.items():
        modes = ("test", "prepare", "consolidate") + (
            ("preshear",) if config.shear.procedure == "jenike" else ())
        for mode in modes:
            stress = None if mode == "prepare" else config.shear.normal_stresses[0]
            scripts[f"{name}_{mode}.py"] = render_shear_script(
                config, stress, 1, mode=mode,
                consolidated_file=None if mode == "prepare" else "consolidated.xml",
                presheared_file="presheared.xml" if mode == "preshear" else None)
    return scripts


def test_every_rendered_script_passes_the_projects_lint(tmp_path):
    """The scripts YADE runs are code a user reads too: each mode's imports are the ones its
    phases use, and ruff's rules of the project hold, but for YADE's star import (its own
    namespace), printf-style messages and long lines (a rendered list is one line)."""
    for name, text in _every_script().items():
        (tmp_path / name).write_text(text)
    done = subprocess.run(
        [sys.executable, "-m", "ruff", "check", "--no-cache", "--isolated", "--line-length",
         "100", "--select", "E,F,W,I,B,UP", "--ignore", "F403,F405,UP031,E501",
         "--target-version", "py311", str(tmp_path)],
        capture_output=True, text=True)
    assert done.returncode == 0, done.stdout + done.stderr


CIRCULAR_PART = "cell_circular.py.j2"


def _hostile_cell_script(config, part: str, hostile, **context) -> dict[str, ast.expr]:
    """The script of `config`'s cell `part` with every value of the context but the cell's
    walls (computed in Python from numbers, as rendered) the hostile string, `context`
    replacing some: checked to have the benign script's structure, its assignments."""
    benign = _parse(render_shear_script(config, 2e4, 1))
    text = TEMPLATE_TEXT + resources.files("yadecal.templates").joinpath(part).read_text()
    context = _template_context(hostile, False) | {"cell_template": part} | context
    env = _environment()
    names = jinja2.meta.find_undeclared_variables(env.parse(text)) - SWITCHES - set(context)
    context |= {name: _Everything(hostile) for name in names}
    context |= cell_values(config, Protocol.for_config(config))
    tree = _parse(_render_template(context))
    assert _masked(tree) == _masked(benign)
    return _assignments(tree)


@pytest.mark.parametrize("hostile", HOSTILE[:8], ids=range(8))
def test_a_hostile_value_everywhere_stays_a_constant_in_the_circular_cell_too(hostile):
    """The circular part's config values as hostile strings: the script has the benign one's
    structure."""
    path = ROOT / "campaigns" / "tiny_circular.toml"
    config = parse_config(tomllib.loads(path.read_text()) | {"preparation": TAMPED}, str(path))
    assigned = _hostile_cell_script(config, CIRCULAR_PART, hostile)
    for name in ("DIAMETER", "INITIAL_OFFSET", "HEIGHT", "COUNT"):
        assert ast.literal_eval(assigned[name]) == hostile, name


ANNULAR_PART = "cell_annular.py.j2"


@pytest.mark.parametrize("hostile", HOSTILE[:8], ids=range(8))
def test_a_hostile_value_everywhere_stays_a_constant_in_the_annular_cell_too(hostile):
    """The annular part's config values as hostile strings, tamped as the scripts above are
    (its lid's bars move with the tamping lid): the script has the benign one's structure."""
    columns = [hostile] * len(force_log_columns("annular"))
    assigned = _hostile_cell_script(
        annular_config(preparation=TAMPED), ANNULAR_PART, hostile, log_columns=columns,
        preparation=_Everything(hostile, {"method": TAMPED["method"]}))
    for name in ("HEIGHT", "COUNT", "LAYERS", "DROP_SPEED"):
        assert ast.literal_eval(assigned[name]) == hostile, name
    assert ast.literal_eval(assigned["LOG_COLUMNS"]) == columns
