"""Issue 11, item 8: the shipped ROS 2 launch XML files, checked without `ros2 launch`.

`ros2 launch` cannot be installed from the package registries here, so each
`launch_configs/NAME.launch.xml` is checked structurally:

1. It is well-formed XML whose elements and attributes are those the ROS 2 Jazzy launch XML
   frontend parses (SCHEMA below), so `ros2 launch` would not refuse it as an unexpected
   attribute or entity, and every substitution in it is one we can evaluate: `$(var NAME)` of
   an `<arg>` declared before it, or `$(dirname)`.
2. Every `<node>` is `pkg="eots_nodes"` and its `exec` is an executable we build
   (`nodes/src/bin/*.rs` and `nodes/src/bin/*/main.rs`), present beside `$EOTS_BIN`.
3. Every `<param name>` is a parameter that node declares: the first column of the
   `Parameters` section of `NODE --help`.
4. It is the twin of `launch_configs/NAME_launch.yaml`: its nodes and parameters, with every
   `<arg>` at its default, equal what `eots launch --check --json NAME_launch.yaml` prints (the
   nodes `eots launch` would start and every parameter it would give them). The rule:
   - the same nodes: the same (exec, name) pairs, the recorder `eots launch` adds by itself
     (`record.enabled`, no `recorder` entry) included;
   - every parameter of origin `config` (the YAML's `parameters`) or `launcher` (what
     `eots launch` adds from the YAML's other fields: `use_sim_time` and `lockstep` from `time`,
     `duration_s`, `config_file` from `gimbal_config`, the added recorder's `topics`) is in the
     XML with an equal value of the same ROS type (20 is an integer, 20.0 a double), paths
     compared after resolving symlinks;
   - parameters of origin `run_folder` (`summary_path`, `stats_path`, the recorder's `path`:
     files in the run folder only `eots launch` makes) may be set to any value in the XML or be
     left out: a `ros2 launch` run writes its outputs where its args say;
   - the XML sets no other parameter, and no namespace, remapping, arguments or parameter
     file, which an `eots-launch/1` file cannot express;
   - restart policies are not compared: `respawn` of ros2 launch restarts a node on any exit,
     including a clean stop at `duration_s`, where `restart: on-failure` does not; the XML files
     do not respawn.

Where the names come from (no XSD ships in ros2/launch or ros2/launch_ros; the frontend's parse
methods are the schema), read from the `jazzy` branches:
- ros2/launch @ 09403fcebedb68dd259e9ab6b35bd8712b6596ec (3.4.3):
  launch/launch/frontend/parser.py `Parser.parse_description` (root `launch`: `deprecated`);
  launch/launch/frontend/expose.py `expose_impl_decorator` (every action entity must be parsed
  completely: an unknown attribute or child is an error);
  launch/launch/action.py `Action.parse` (`if`, `unless` on every action);
  launch/launch/actions/declare_launch_argument.py `@expose_action('arg')` (`name`, `default`,
  `description`, children `choice` with `value`);
  launch/launch/actions/execute_process.py `ExecuteProcess.parse` (`cwd`, `name`, `on_exit`,
  `launch-prefix`, `output`, `respawn`, `respawn_max_retries`, `respawn_delay`,
  `sigkill_timeout`, `sigterm_timeout`, `shell`, `emulate_tty`, children `env` with `name`,
  `value`);
  launch/launch/actions/set_launch_configuration.py `@expose_action('let')` (`name`, `value`);
  launch/launch/actions/group_action.py `@expose_action('group')` (`scoped`, `forwarding`,
  children `keep` with `name`, `value`);
  launch_xml/launch_xml/entity.py `Entity.get_attr` (attribute `X-sep` beside `X` splits it into
  a list; values are coerced by launch/launch/utilities/type_utils.py `coerce_to_type`, i.e.
  `yaml.safe_load`, an empty string kept);
  launch/launch/substitutions/launch_configuration.py (`var`), this_launch_file_dir.py
  (`dirname`).
- ros2/launch_ros @ 62c56e53e86812023697fe330c83d327f54e7b18 (0.26.6):
  launch_ros/launch_ros/actions/node.py `@expose_action('node')`, `Node.parse` (the
  ExecuteProcess attributes but `cmd`, and `args`, `ros_args`, `node-name`, `name`,
  `exec_name`, `pkg`, `exec`, `namespace`, children `remap` with `from`, `to`, and `param`) and
  `Node.parse_nested_parameters` (`param`: `name` with `value` and optional `type`, or nested
  `param` children; or `from` with optional `allow_substs`);
  launch_ros/launch_ros/utilities/evaluate_parameters.py (a substituted value is read by
  `yaml.safe_load`, an empty one as '').
"""
import json
import os
import pathlib
import re
import shutil
import subprocess
import xml.etree.ElementTree as ET

import pytest
import yaml

ROOT = pathlib.Path(__file__).resolve().parents[2]
# Another folder of launch configs to check instead (e.g. an older revision's).
CONFIG_DIR = pathlib.Path(os.environ.get("EOTS_LAUNCH_CONFIGS", ROOT / "launch_configs"))
PACKAGE = "eots_nodes"  # the ROS package the node executables install as (nodes/README.md)

_ACTION = {"if", "unless"}
_EXECUTE_PROCESS = {
    "cwd", "name", "on_exit", "launch-prefix", "output", "respawn", "respawn_max_retries",
    "respawn_delay", "sigkill_timeout", "sigterm_timeout", "shell", "emulate_tty",
}
# Element -> (attributes, children). Actions also take `if`/`unless`; only the actions whose
# parse methods were read are listed (an action not listed is refused by this test, not
# necessarily by ros2 launch: extend SCHEMA from its parse method when one is needed).
SCHEMA = {
    "launch": ({"deprecated"}, "actions"),
    "arg": (_ACTION | {"name", "default", "description"}, {"choice"}),
    "choice": ({"value"}, set()),
    "let": (_ACTION | {"name", "value"}, set()),
    "group": (_ACTION | {"scoped", "forwarding"}, "actions+keep"),
    "keep": ({"name", "value"}, set()),
    "node": (
        _ACTION | _EXECUTE_PROCESS
        | {"args", "ros_args", "node-name", "exec_name", "pkg", "exec", "namespace"},
        {"env", "remap", "param"},
    ),
    "env": ({"name", "value"}, set()),
    "remap": ({"from", "to"}, set()),
    "param": ({"name", "value", "type", "from", "allow_substs"}, {"param"}),
}
ACTIONS = {"arg", "let", "group", "node"}
# What an `eots-launch/1` node entry cannot say.
NO_TWIN_ATTRIBUTES = {"namespace", "args", "ros_args", "node-name", "if", "unless"}

PARAM_TYPES = {"str": str, "bool": bool, "int": int, "float": float}


def schema_problems(root):
    """Elements or attributes the Jazzy launch XML frontend does not parse."""
    problems = []
    if root.tag != "launch":
        return [f"root element is <{root.tag}>, not <launch>"]

    def visit(el, allowed_here, where):
        if el.tag not in allowed_here:
            problems.append(f"{where}: <{el.tag}> is not allowed here")
            return
        attrs, children = SCHEMA[el.tag]
        for a in el.attrib:
            base = a[:-4] if a.endswith("-sep") else a
            if base not in attrs or (base != a and base not in el.attrib):
                problems.append(f"{where}: <{el.tag}> has no attribute {a!r}")
        if children == "actions":
            inner = ACTIONS
        elif children == "actions+keep":
            inner = ACTIONS | {"keep"}
        else:
            inner = children
        for i, c in enumerate(el):
            visit(c, inner, f"{where}/{c.tag}[{i}]")

    visit(root, {"launch"}, "launch")
    return problems


_SUBST = re.compile(r"\$\(([^()]*)\)")


def substitute(text, args, xml_dir, where, problems):
    """`text` with `$(var NAME)` and `$(dirname)` done; anything else is a problem."""
    def one(m):
        words = m.group(1).split()
        if words == ["dirname"]:
            return str(xml_dir)
        if len(words) == 2 and words[0] == "var":
            if words[1] not in args:
                problems.append(f"{where}: $(var {words[1]}) names no <arg> declared before it")
                return ""
            return args[words[1]]
        problems.append(f"{where}: substitution $({m.group(1)}) is not evaluated by this test")
        return ""

    return _SUBST.sub(one, text)


def param_value(el, args, xml_dir, where, problems):
    """A `<param>`'s value as launch_ros gives it to the node (yaml rules, '' kept)."""
    raw = el.get("value")
    if raw is None:
        problems.append(f"{where}: <param> without value (nested or from= params have no twin)")
        return None
    type_name = el.get("type")

    def typed(text):
        text = substitute(text, args, xml_dir, where, problems)
        if type_name == "str":
            return text
        value = yaml.safe_load(text) if text else ""
        if type_name in PARAM_TYPES and not isinstance(value, PARAM_TYPES[type_name]):
            problems.append(f"{where}: {text!r} is not of type {type_name}")
        elif type_name not in (None, "yaml", *PARAM_TYPES):
            problems.append(f"{where}: type {type_name!r} is not checked by this test")
        return value

    if el.get("value-sep") is not None:
        return [typed(item) for item in raw.split(el.get("value-sep"))]
    return typed(raw)


def read_launch_xml(path):
    """(nodes, problems): nodes as {name: {"exec", "pkg", "params": {name: value}, "el"}} with
    every <arg> at its default."""
    problems = []
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as e:
        return {}, [f"not well-formed XML: {e}"]
    problems += schema_problems(root)
    xml_dir = path.resolve().parent
    args, nodes = {}, {}
    for i, el in enumerate(root):
        where = f"{path.name}: <{el.tag}>[{i}]"
        if el.tag == "arg":
            name = el.get("name")
            if name is None or el.get("default") is None:
                problems.append(f"{where}: every <arg> needs a name and a default here")
                continue
            args[name] = substitute(el.get("default"), args, xml_dir, where, problems)
            choices = [c.get("value") for c in el.findall("choice")]
            if choices and args[name] not in choices:
                problems.append(f"{where}: default {args[name]!r} is not one of {choices}")
        elif el.tag == "node":
            exe, pkg, name = el.get("exec"), el.get("pkg"), el.get("name")
            where = f"{path.name}: node {name or exe}"
            if exe is None or name is None:
                problems.append(f"{where}: needs exec and name attributes")
                continue
            if name in nodes:
                problems.append(f"{where}: two nodes named {name}")
            for a in sorted(NO_TWIN_ATTRIBUTES & set(el.attrib)):
                problems.append(f"{where}: {a}= has no counterpart in eots-launch/1")
            for c in el:
                if c.tag != "param":
                    problems.append(f"{where}: <{c.tag}> has no counterpart in eots-launch/1")
            params = {}
            for p in el.findall("param"):
                pname = p.get("name")
                if pname is None:
                    problems.append(f"{where}: <param> without a name")
                    continue
                if pname in params:
                    problems.append(f"{where}: parameter {pname} set twice")
                params[pname] = param_value(p, args, xml_dir, f"{where}: {pname}", problems)
            nodes[name] = {"exec": exe, "pkg": pkg, "params": params, "el": el}
        else:
            problems.append(f"{path.name}: <{el.tag}> at the top level is not evaluated here")
    return nodes, problems


def built_executables():
    bins = ROOT / "nodes" / "src" / "bin"
    # A binary is `src/bin/NAME.rs` or, split in modules, `src/bin/NAME/main.rs` (cargo's rule).
    return sorted([p.stem for p in bins.glob("*.rs")] + [p.parent.name for p in bins.glob("*/main.rs")])


_DECLARED = {}


def declared_parameters(bin_dir, exe):
    """The first column of the `Parameters` section of `exe --help`."""
    if exe not in _DECLARED:
        out = subprocess.run([str(bin_dir / exe), "--help"], capture_output=True, text=True,
                             timeout=60)
        assert out.returncode == 0, f"{exe} --help: {out.returncode} {out.stderr}"
        lines = out.stdout.splitlines()
        starts = [i for i, line in enumerate(lines) if line.startswith("Parameters")]
        assert starts, f"{exe} --help prints no Parameters section:\n{out.stdout}"
        names = set()
        for line in lines[starts[0] + 1:]:
            if not line.strip():
                break
            assert line[0].isspace(), f"{exe} --help: {line!r}"
            names.add(line.split()[0])
        assert names, f"{exe} --help lists no parameters"
        _DECLARED[exe] = names
    return _DECLARED[exe]


def same_value(a, b):
    """Equal and of the same ROS type (bool, integer, double, string, or arrays of them)."""
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(same_value(x, y) for x, y in zip(a, b))
    if type(a) is not type(b):
        return False
    if isinstance(a, str) and a != b and a.startswith("/") and b.startswith("/"):
        return os.path.realpath(a) == os.path.realpath(b)
    return a == b


def launcher_nodes(eots_bin, yaml_path):
    """`eots launch --check --json YAML`: {name: node} of what `eots launch` would start."""
    out = subprocess.run(
        [str(eots_bin), "launch", str(yaml_path), "--check", "--json",
         "--node-dir", str(eots_bin.parent)],
        capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    try:
        report = json.loads(out.stdout)
    except json.JSONDecodeError:
        pytest.fail(f"eots launch --check --json printed no JSON object: {out.stdout!r}")
    return {n["name"]: n for n in report["nodes"]}


def check_pair(eots_bin, xml_path, yaml_path):
    """Everything wrong with `xml_path` as a launch XML of ours and the twin of `yaml_path`."""
    nodes, problems = read_launch_xml(xml_path)
    bin_dir = eots_bin.parent
    built = built_executables()
    for name, n in nodes.items():
        where = f"{xml_path.name}: node {name}"
        if n["pkg"] != PACKAGE:
            problems.append(f"{where}: pkg is {n['pkg']!r}, not {PACKAGE!r}")
        if n["exec"] not in built:
            problems.append(f"{where}: exec {n['exec']!r} is none of ours ({', '.join(built)})")
            continue
        if not (bin_dir / n["exec"]).is_file():
            problems.append(f"{where}: {bin_dir / n['exec']} is not built")
            continue
        declared = declared_parameters(bin_dir, n["exec"])
        for p in sorted(set(n["params"]) - declared):
            problems.append(f"{where}: {p} is not a parameter of {n['exec']} (see --help)")
    twin = launcher_nodes(eots_bin, yaml_path)
    for name in sorted(set(twin) - set(nodes)):
        problems.append(f"{xml_path.name}: no node {name} ({twin[name]['executable']}), "
                        f"which `eots launch {yaml_path.name}` starts")
    for name in sorted(set(nodes) - set(twin)):
        problems.append(f"{xml_path.name}: node {name} is not in {yaml_path.name}")
    for name in sorted(set(nodes) & set(twin)):
        x, t = nodes[name], twin[name]
        where = f"{xml_path.name}: node {name}"
        if x["exec"] != t["executable"]:
            problems.append(f"{where}: exec {x['exec']}, {yaml_path.name}: {t['executable']}")
        for p, spec in sorted(t["parameters"].items()):
            if p not in x["params"]:
                if spec["origin"] != "run_folder":
                    problems.append(f"{where}: {p} is missing ({yaml_path.name}: "
                                    f"{spec['value']!r}, origin {spec['origin']})")
            elif spec["origin"] != "run_folder" and not same_value(x["params"][p],
                                                                    spec["value"]):
                problems.append(f"{where}: {p} is {x['params'][p]!r}, {yaml_path.name}: "
                                f"{spec['value']!r} (origin {spec['origin']})")
        for p in sorted(set(x["params"]) - set(t["parameters"])):
            problems.append(f"{where}: {p} is not set by {yaml_path.name}")
    return problems


def launch_xml_files():
    files = sorted(CONFIG_DIR.glob("*.launch.xml"))
    assert files, f"no *.launch.xml in {CONFIG_DIR}"
    return files


def twin_of(xml_path):
    return xml_path.with_name(xml_path.name[: -len(".launch.xml")] + "_launch.yaml")


@pytest.mark.parametrize("xml_path", launch_xml_files(), ids=lambda p: p.name)
def test_launch_xml_is_valid_and_the_twin_of_its_launch_yaml(eots_bin, xml_path):
    yaml_path = twin_of(xml_path)
    assert yaml_path.is_file(), f"{xml_path.name} has no twin {yaml_path.name}"
    problems = check_pair(eots_bin, xml_path, yaml_path)
    assert not problems, "\n".join(problems)


def test_help_parser_reads_every_node_and_the_common_parameters(eots_bin):
    for exe in built_executables():
        names = declared_parameters(eots_bin.parent, exe)
        assert {"use_sim_time", "realtime_priority"} <= names, (exe, names)
    assert "pan.kp_nm_s_per_rad" in declared_parameters(eots_bin.parent,
                                                         "stabilization_controller")


# Each defect the check must report, made in a copy of the shipped files: (file, old, new,
# what the report says).
DEFECTS = [
    ("realtime.launch.xml", '<arg name="mode" default="synth"', '<arg name="mode" default="relay"',
     "mode"),
    ("realtime.launch.xml", 'name="gimbal_plant" output="screen"',
     'name="gimbal_plant" output="screen" respawn_max_retry="3"', "respawn_max_retry"),
    ("paper.launch.xml", '<param name="lockstep" value="true"/>',
     '<param name="lockstep" value="true"/>\n    <param name="kp" value="1.0"/>',
     "kp is not a parameter of gimbal_plant"),
    ("paper.launch.xml", '<arg name="duration_s" default="20.0"',
     '<arg name="duration_s" default="20"', "duration_s is 20,"),
    ("paper.launch.xml", 'exec="gimbal_plant"', 'exec="gimbal_sim"', "gimbal_sim"),
    ("paper.launch.xml", '<param name="use_sim_time" value="true"/>\n    <param name="config_file" '
     'value="$(var config_file)"/>\n    <param name="lockstep"',
     '<param name="config_file" value="$(var config_file)"/>\n    <param name="lockstep"',
     "use_sim_time is missing"),
    ("paper.launch.xml", '<node pkg="eots_nodes" exec="recorder" name="recorder"',
     '<node pkg="eots_nodes" exec="recorder" name="recorder2"', "no node recorder"),
    ("paper.launch.xml", '<param name="path" value="$(var bag_path)"/>',
     '<param name="path" value="$(var bag)"/>', "$(var bag) names no <arg>"),
    ("paper.launch.xml", "</launch>", "<include file='x.launch.xml'/></launch>",
     "<include> is not allowed"),
    ("paper_launch.yaml", "      mode: synth", "      mode: synth\n      seed: 7",
     "seed is missing"),
]


@pytest.mark.parametrize("defect", DEFECTS, ids=lambda d: d[3])
def test_each_kind_of_defect_is_reported(eots_bin, tmp_path, defect):
    name, old, new, needle = defect
    for f in ("paper.launch.xml", "paper_launch.yaml", "paper.yaml",
              "realtime.launch.xml", "realtime_launch.yaml"):
        text = (CONFIG_DIR / f).read_text()
        if f == name:
            assert old in text, (f, old)
            text = text.replace(old, new, 1)
        (tmp_path / f).write_text(text)
    shutil.copytree(CONFIG_DIR / "profiles", tmp_path / "profiles")
    xml_path = tmp_path / (name if name.endswith(".xml") else
                           name.replace("_launch.yaml", ".launch.xml"))
    problems = check_pair(eots_bin, xml_path, twin_of(xml_path))
    assert any(needle in p for p in problems), "\n".join(problems) or "no problem reported"
