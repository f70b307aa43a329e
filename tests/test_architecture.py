"""The layout rules of docs/architecture.md that import-linter does not check.

- the layers written in docs/architecture.md are the contract's (pyproject.toml), in order;
- every top-level module or package of parapath belongs to a layer of the contract;
- no source module over 600 lines and no function body over 80 lines (docstring not
  counted), unless its docstring says "One concept" (the reason it does not split). The
  ones still over from before the limit (issue 21) are listed in ``STILL_OVER``: the list
  may only shrink (a listed item that is no longer over fails too, so it gets crossed off).
"""

from __future__ import annotations

import ast
import re
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src" / "parapath"
MAX_MODULE_LINES = 600
MAX_FUNCTION_LINES = 80
EXEMPT = "One concept"
#: Modules and functions over the limits that are still to be split (issue 21, item 6).
STILL_OVER: set[str] = {
    "parapath/actuators.py",
    "parapath/actuators.py:actuators_from_config",
    "parapath/cli/run_commands.py:_cmd_optimize",
    "parapath/cli/robot_commands.py:_cmd_torques",
    "parapath/cli/parser.py:build_parser",
    "parapath/config/loader.py:problem_from_config",
    "parapath/optimizers/api.py",
    "parapath/optimizers/global_search.py:run_gaot",
    "parapath/reporting/animation.py",
    "parapath/reporting/folders.py",
    "parapath/reporting/outputs.py:problem_to_dict",
    "parapath/robots/capaman/inverse_kinematics.py:inverse_kinematics_position",
    "parapath/robots/capaman/mjcf_builder.py:build_mjcf",
    "parapath/robots/capaman/mujoco_model.py",
    "parapath/studies/delta/report.py:write_figures_and_report",
    "parapath/studies/paper/pipeline.py:reproduce_paper",
    "parapath/studies/paper/report.py:write_figures_and_report",
    "parapath/studies/sweeps/runner.py:sweep",
    "parapath/studies/sweeps/spec.py:parse_sweep",
}


def _contract_layers() -> list[list[str]]:
    cfg = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["importlinter"]
    (layers,) = [c["layers"] for c in cfg["contracts"] if c["type"] == "layers"]
    return [[m.strip() for m in layer.split("|")] for layer in layers]


def test_the_documented_layers_are_the_contract():
    text = (ROOT / "docs" / "architecture.md").read_text()
    rows = re.findall(r"^\| (\d+) \| (.+?) \| .+ \|$", text, flags=re.M)
    documented = [re.findall(r"`(parapath[\w.]*)`", packages) for _, packages in rows]
    assert documented == _contract_layers()
    for layer in _contract_layers():
        for module in layer:
            assert f'{module.split(".")[-1]}["{module}' in text, f"{module} not in the picture"


def test_every_top_level_module_is_in_a_layer():
    layered = {m for layer in _contract_layers() for m in layer}
    top = {
        f"parapath.{p.stem if p.is_file() else p.name}"
        for p in SRC.iterdir()
        if (p.suffix == ".py" and p.name not in ("__init__.py", "__main__.py"))
        or (p.is_dir() and (p / "__init__.py").exists())
    }
    assert top - layered == set()


def _body_lines(node: ast.FunctionDef | ast.AsyncFunctionDef) -> int:
    body = node.body
    first = body[0]
    is_doc = (
        isinstance(first, ast.Expr)
        and isinstance(first.value, ast.Constant)
        and isinstance(first.value.value, str)
    )
    start = body[1].lineno if is_doc and len(body) > 1 else first.lineno
    return node.end_lineno - start + 1 if node.end_lineno else 0


def test_modules_and_functions_are_short_or_say_why():
    over = []
    for path in sorted(SRC.rglob("*.py")):
        text = path.read_text()
        tree = ast.parse(text)
        name = path.relative_to(SRC.parent)
        n_lines = len(text.splitlines())
        if n_lines > MAX_MODULE_LINES and EXEMPT not in (ast.get_docstring(tree) or ""):
            over.append(f"{name}")
        for node in ast.walk(tree):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                n = _body_lines(node)
                if n > MAX_FUNCTION_LINES and EXEMPT not in (ast.get_docstring(node) or ""):
                    over.append(f"{name}:{node.name}")
    new = sorted(set(over) - STILL_OVER)
    assert new == [], "over the size limits:\n" + "\n".join(new)
    done = sorted(STILL_OVER - set(over))
    assert done == [], "no longer over the limits: cross off STILL_OVER\n" + "\n".join(done)
