"""Finding, reading and parsing scenario files: UTF-8 text only, YAML whose
syntax errors keep their line and column, no key given twice in a mapping
(YAML would keep the last one silently)."""

import importlib.resources
from pathlib import Path

import yaml
from pydrake.common.yaml import yaml_load_data, yaml_load_typed

from blf_drake.scenario.schema import SCALAR_OR_LIST, Scenario, ScenarioError
from blf_drake.scenario.shape import check_shape


def shipped_scenarios() -> list[str]:
    folder = importlib.resources.files("blf_drake.scenarios")
    return sorted(
        Path(f.name).stem for f in folder.iterdir() if f.name.endswith(".yaml")
    )


def find_scenario(name_or_path: str) -> Path:
    candidate = (
        importlib.resources.files("blf_drake.scenarios") / f"{name_or_path}.yaml"
    )
    if candidate.is_file():
        return Path(str(candidate))
    path = Path(name_or_path).expanduser()
    if path.is_dir():
        raise ScenarioError(
            f"scenario '{name_or_path}': is a folder, not a scenario file (name "
            "the YAML file in it)"
        )
    if not path.is_file():
        stem = Path(name_or_path).stem
        hint = (
            f"; did you mean the shipped scenario '{stem}'?"
            if stem in shipped_scenarios() and stem != name_or_path
            else ""
        )
        raise ScenarioError(
            f"scenario '{name_or_path}': no such file nor shipped scenario "
            f"({', '.join(shipped_scenarios())}){hint}"
        )
    return path


def load_scenario(name_or_path: str) -> Scenario:
    """Loads a shipped scenario by name, or a scenario file by path."""
    path = find_scenario(name_or_path)
    try:
        data = path.read_bytes()
    except OSError as error:
        raise ScenarioError(
            f"scenario '{name_or_path}': unreadable ({error})"
        ) from None
    scenario = parse_scenario(decode_text(data, f"scenario '{name_or_path}'"))
    scenario.name = path.stem
    scenario.folder = str(path.parent)
    return scenario


def decode_text(data: bytes, where: str = "scenario") -> str:
    """``data`` as UTF-8 text, or a ScenarioError naming the first bad byte."""
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as error:
        line = data.count(b"\n", 0, error.start) + 1
        column = error.start - (data.rfind(b"\n", 0, error.start) + 1) + 1
        raise ScenarioError(
            f"{where}: not UTF-8 text (byte 0x{data[error.start]:02x} at line "
            f"{line}, column {column})"
        ) from None


def parse_scenario(text: str | bytes) -> Scenario:
    """Parses scenario YAML text; checks keys and shapes, not values."""
    if isinstance(text, bytes):
        text = decode_text(text)
    _check_yaml(text)
    try:
        raw = yaml_load_data(text)
    except Exception as error:
        first = str(error).strip().splitlines()[0]
        raise ScenarioError(f"scenario is not valid YAML: {first}") from None
    if not isinstance(raw, dict):
        raise ScenarioError(f"scenario must be a mapping of keys, not {raw!r}")
    _per_body_uncertainty(raw)
    check_shape(Scenario, raw, "")
    # One frequency or offset for all joints may be written as a plain number.
    trajectory = raw.get("trajectory", {})
    for key in SCALAR_OR_LIST:
        if isinstance(trajectory.get(key), int | float):
            trajectory[key] = [trajectory[key]]
    try:
        # (Key order is kept: designs run and print in the order written.)
        return yaml_load_typed(
            schema=Scenario, data=yaml.safe_dump(raw, sort_keys=False)
        )
    except Exception as error:  # a type the shape check let through
        first = str(error).strip().splitlines()[0]
        raise ScenarioError(f"scenario: {first}") from None


def _per_body_uncertainty(raw: dict) -> None:
    """``uncertainty.bodies`` written as a mapping {body: fraction} is read
    into ``uncertainty.body_fractions`` (one YAML key, two types)."""
    section = raw.get("uncertainty")
    if not isinstance(section, dict) or not isinstance(section.get("bodies"), dict):
        return
    if "body_fractions" in section:
        raise ScenarioError(
            "uncertainty: give 'bodies' as a mapping or 'body_fractions', not both"
        )
    section["body_fractions"] = section.pop("bodies")


def _check_yaml(text: str) -> None:
    """YAML syntax (with line and column) and keys given twice in a mapping.

    Drake's ``yaml_load_data`` (PyYAML) keeps the last of two equal keys
    without a word: the composed node tree still has both, with their lines.
    """
    try:
        root = yaml.compose(text, Loader=yaml.SafeLoader)
    except RecursionError:
        raise ScenarioError(
            "scenario is not valid YAML: nested deeper than it can be read "
            f"(a scenario needs {MAX_DEPTH} levels at most)"
        ) from None
    except yaml.MarkedYAMLError as error:
        raise ScenarioError(
            f"scenario is not valid YAML: {_yaml_problem(error)}"
        ) from None
    except yaml.YAMLError as error:  # a character YAML refuses (ReaderError)
        position = getattr(error, "position", None)
        first = str(error).strip().splitlines()[0]
        if position is not None:
            line = text.count("\n", 0, position) + 1
            column = position - (text.rfind("\n", 0, position) + 1) + 1
            first += f" at line {line}, column {column}"
        raise ScenarioError(f"scenario is not valid YAML: {first}") from None
    if root is not None:
        _check_size(root)
        _check_duplicate_keys(root, "", set())


#: The most YAML nodes a scenario may expand to (its aliases counted where
#: they stand) and the deepest nesting: far above any real scenario, far
#: below what an alias bomb (a few lines, 10^9 nodes) asks for.
MAX_NODES = 1_000_000
MAX_DEPTH = 64


def _check_size(root: yaml.Node) -> None:
    """Refuses YAML whose aliases expand past :data:`MAX_NODES` nodes, or
    nested deeper than :data:`MAX_DEPTH`, before anything expands it."""
    expanded: dict[int, int] = {}
    # Post-order without recursion: (node, depth, children counted yet).
    stack = [(root, 1, False)]
    while stack:
        node, depth, done = stack.pop()
        if depth > MAX_DEPTH:
            raise ScenarioError(
                f"scenario: YAML nested deeper than {MAX_DEPTH} levels (at line "
                f"{node.start_mark.line + 1})"
            )
        if id(node) in expanded:
            continue
        if isinstance(node, yaml.MappingNode):
            children = [n for pair in node.value for n in pair]
        elif isinstance(node, yaml.SequenceNode):
            children = list(node.value)
        else:
            expanded[id(node)] = 1
            continue
        if not done:
            stack.append((node, depth, True))
            stack.extend(
                (c, depth + 1, False) for c in children if id(c) not in expanded
            )
            continue
        total = 1 + sum(expanded[id(c)] for c in children)
        if total > MAX_NODES:
            raise ScenarioError(
                f"scenario: its YAML aliases expand to more than {MAX_NODES} values "
                f"(at line {node.start_mark.line + 1}): an alias bomb, or a file "
                "no scenario needs"
            )
        expanded[id(node)] = total


def _yaml_problem(error: yaml.MarkedYAMLError) -> str:
    def at(mark) -> str:
        return f"line {mark.line + 1}, column {mark.column + 1}"

    parts = []
    if error.problem:
        parts.append(error.problem)
        if error.problem_mark is not None:
            parts[-1] += f" at {at(error.problem_mark)}"
    if error.context:
        context = error.context
        if error.context_mark is not None:
            context += f" at {at(error.context_mark)}"
        parts.append(f"({context})")
    return " ".join(parts) or str(error).strip().splitlines()[0]


def _check_duplicate_keys(node: yaml.Node, where: str, seen_nodes: set) -> None:
    if id(node) in seen_nodes:  # an alias: its node is checked once
        return
    seen_nodes.add(id(node))
    if isinstance(node, yaml.MappingNode):
        first: dict[str, str] = {}
        for key, value in node.value:
            if key.tag == "tag:yaml.org,2002:merge" or not isinstance(
                key, yaml.ScalarNode
            ):
                _check_duplicate_keys(value, where, seen_nodes)
                continue
            path = f"{where}.{key.value}" if where else key.value
            mark = key.start_mark
            at = f"line {mark.line + 1}, column {mark.column + 1}"
            if key.value in first:
                raise ScenarioError(
                    f"duplicate key '{path}' at {at} (first at {first[key.value]}): "
                    "YAML would keep only the last; give each key once"
                )
            first[key.value] = at
            _check_duplicate_keys(value, path, seen_nodes)
    elif isinstance(node, yaml.SequenceNode):
        for i, item in enumerate(node.value):
            _check_duplicate_keys(item, f"{where}[{i}]", seen_nodes)
