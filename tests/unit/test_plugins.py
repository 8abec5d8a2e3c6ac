"""plugins.load_all(): built-in modules, entry points, idempotence, errors that name the plugin."""

from __future__ import annotations

import subprocess
import sys
import textwrap
from importlib.metadata import EntryPoint

import pytest

from contactplan import plugins
from contactplan.registry import ALL_REGISTRIES, LOGGERS, SEARCHERS


def test_load_all_registers_builtins_and_is_idempotent():
    first = plugins.load_all()
    before = {kind: reg.names() for kind, reg in ALL_REGISTRIES.items()}
    assert plugins.load_all() == first
    assert plugins.load_all(force=True) == first
    after = {kind: reg.names() for kind, reg in ALL_REGISTRIES.items()}
    assert before == after
    assert {"none", "wandb"} <= set(LOGGERS.names())


def test_builtin_list_names_the_loggers_and_the_planning_modules():
    assert "contactplan.loggers.none" in plugins.BUILTIN_MODULES
    assert all(m.startswith("contactplan.") for m in plugins.BUILTIN_MODULES)


def test_a_builtin_that_does_not_exist_is_an_error(monkeypatch):
    monkeypatch.setattr(
        plugins, "BUILTIN_MODULES", ["contactplan.no_such_module", "contactplan.loggers.none"]
    )
    with pytest.raises(ModuleNotFoundError, match="contactplan.no_such_module"):
        plugins.load_all(force=True)


def test_a_missing_dependency_inside_a_builtin_is_raised(tmp_path, monkeypatch):
    (tmp_path / "cp_tmp_needs_missing.py").write_text("import cp_tmp_not_installed_anywhere\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setattr(plugins, "BUILTIN_MODULES", ["cp_tmp_needs_missing"])
    with pytest.raises(ModuleNotFoundError, match="cp_tmp_not_installed_anywhere"):
        plugins.load_all(force=True)
    sys.modules.pop("cp_tmp_needs_missing", None)


def test_a_failing_plugin_raises_an_error_naming_it(tmp_path, monkeypatch):
    (tmp_path / "cp_tmp_broken_plugin.py").write_text("raise RuntimeError('half-written plugin')\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    ep = EntryPoint(name="broken", value="cp_tmp_broken_plugin", group=plugins.ENTRY_POINT_GROUP)
    monkeypatch.setattr(plugins, "plugin_entry_points", lambda: [ep])
    with pytest.raises(plugins.PluginError, match=r"plugin 'broken'.*half-written plugin"):
        plugins.load_all(force=True)
    sys.modules.pop("cp_tmp_broken_plugin", None)


def test_plugin_entry_points_are_loaded(tmp_path, monkeypatch):
    (tmp_path / "cp_tmp_good_plugin.py").write_text(
        textwrap.dedent(
            """
            from contactplan.registry import SEARCHERS

            @SEARCHERS.register("cp_tmp_searcher")
            class S:
                pass
            """
        )
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    ep = EntryPoint(name="good", value="cp_tmp_good_plugin", group=plugins.ENTRY_POINT_GROUP)
    monkeypatch.setattr(plugins, "plugin_entry_points", lambda: [ep])
    monkeypatch.setattr(SEARCHERS, "_builders", dict(SEARCHERS._builders))  # undone after the test
    assert plugins.load_all(force=True) == ["good"]
    assert "cp_tmp_searcher" in SEARCHERS
    sys.modules.pop("cp_tmp_good_plugin", None)


def test_installed_plugins_register_their_components():
    names = {ep.name for ep in plugins.plugin_entry_points()}
    if "example" not in names:
        pytest.skip("the example plugin is not installed (make test installs it)")
    plugins.load_all()
    assert "random_shooting" in SEARCHERS


def test_search_path_plugin_finds_conf_dirs_without_importing_plugins():
    code = textwrap.dedent(
        """
        import sys
        from hydra_plugins.contactplan_searchpath.searchpath import plugin_conf_dirs
        from contactplan import plugins
        dirs = plugin_conf_dirs()
        for ep in plugins.plugin_entry_points():
            assert ep.module.split(".")[0] not in sys.modules, ep
        for name, conf in dirs:
            assert conf.is_dir() and conf.name == "conf", conf
        print(sorted(name for name, _ in dirs))
        """
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    if any(ep.name == "example" for ep in plugins.plugin_entry_points()):
        assert "'example'" in out
