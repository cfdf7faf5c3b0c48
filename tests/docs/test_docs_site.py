"""The docs site's generated pages cover what they claim: every public name in the API
reference, every scenario key the parser accepts in the format page, every subcommand and
flag in the CLI page (docs/hooks.py generates them at build time; CI builds the site
with ``mkdocs build --strict``)."""

import importlib.util
import re
from pathlib import Path

import pytest

import usvjax
from usvjax.config import environment, guidance, scenario
from usvjax.config.schema import TABLES, format_markdown, keys_of
from usvjax.elements import ELEMENTS
from usvjax.vessels.mmg import MMG_TABLE

ROOT = Path(__file__).resolve().parents[2]
_spec = importlib.util.spec_from_file_location("docs_hooks", ROOT / "docs" / "hooks.py")
hooks = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(hooks)


def test_every_public_name_is_in_the_api_reference():
    index = hooks._api_index()
    documented = {m for modules in hooks.public_modules().values() for m in modules}
    for name in usvjax.__all__:
        assert f"`usvjax.{name}`" in index, name
        assert hooks.defining_module(name) in documented, name


def test_every_module_with_public_names_has_a_reference_page():
    import pkgutil

    pages = {m for modules in hooks.public_modules().values() for m in modules}
    for info in pkgutil.walk_packages(usvjax.__path__, "usvjax."):
        if info.ispkg or info.name.startswith("usvjax.cli") or info.name == "usvjax.__main__":
            continue
        mod = importlib.import_module(info.name)
        if getattr(mod, "__all__", None):
            assert info.name in pages, info.name


def _section(page: str, table: str) -> str:
    head = f"[[{table}]]" if table == "actuators.thrusters" else f"[{table}]"
    start = page.index(f"### `{head}`")
    end = page.find("### ", start + 4)
    return page[start : end if end > 0 else None]


def test_the_parser_checks_the_keys_the_format_page_lists():
    for table, keys in scenario._KEYS.items():
        extra = set(usvjax.VesselParams._fields) if table in ("vessel", "model") else set()
        if table == "vessel":  # <MMG key>
            extra |= MMG_TABLE | {"rho"}
        assert keys == keys_of(table) | extra, table
    assert guidance._GUIDANCE_KEYS == keys_of("guidance")
    assert environment._WIND_KEYS == keys_of("environment.wind")
    page = format_markdown()
    for table in TABLES:
        section = _section(page, table)
        for key in TABLES[table]:
            assert f"| `{key}` |" in section, (table, key)
    for name in ELEMENTS:
        section = page[page.index(f"### `[{ELEMENTS[name].section}.{name}]`") :]
        for key in ELEMENTS[name].keys:
            assert f"| `{key}` |" in section, (name, key)


def test_a_key_the_page_does_not_list_is_refused():
    # the other direction: the page is the whole format, nothing else is accepted
    for table in ("simulation", "trajectory", "sensors", "actuators"):
        with pytest.raises(ValueError, match=r"unknown key\(s\) \['bogus'\]"):
            scenario.parse_scenario({table: {"bogus": 1}})
    for sub in ("waves", "wind", "current"):
        with pytest.raises(ValueError, match=r"unknown key\(s\) \['bogus'\]"):
            scenario.parse_scenario({"environment": {sub: {"bogus": 1}}})


def test_every_subcommand_and_flag_is_in_the_cli_page():
    from usvjax.cli.parser import build_parser

    page = hooks.cli_markdown()
    parser = build_parser()
    sub = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    for name, p in sub.choices.items():
        assert f"## `usvjax {name}`" in page
        for action in p._actions:
            for flag in action.option_strings:
                assert re.search(rf"(^|[\s\[,]){re.escape(flag)}\b", page), (name, flag)


@pytest.mark.slow
def test_the_readmes_python_example_runs():
    import jax

    text = (ROOT / "README.md").read_text()
    code = re.search(r"## One example\n\n```python\n(.*?)```", text, re.S).group(1)
    namespace: dict = {}
    exec(compile(code, "README.md", "exec"), namespace)  # noqa: S102
    assert namespace["metrics"].miac.shape == (64, 3)
    assert jax.numpy.all(jax.numpy.isfinite(namespace["res"].metrics.miac))
