"""Plugin discovery without importlib.metadata's import cost (issue 15): the entry-point scan of edlpipe.plugins
against importlib.metadata itself, its fallbacks, a plugin installed after a first scan; the cheaper hookimpl
search against pluggy's own; the CLI's lazily imported commands."""

from __future__ import annotations

import importlib
import importlib.metadata as md
import subprocess
import sys
import zipfile
from pathlib import Path

import pluggy
import pytest

from edlpipe import hookimpl, hookspecs, make_plugin_manager
from edlpipe.plugins import BUILTIN_PLUGINS, PluginLoadError, _PluginManager, _scan_entry_points, entry_points

GROUPS = ("edlpipe", "console_scripts", "pytest11", "edlpipe_test_other")


def _dist(site: Path, folder: str, entry_points_txt: str | None, name: str | None = None) -> Path:
    """A metadata folder ``site/folder`` with METADATA (Name from the folder unless given) and entry_points.txt."""
    info = site / folder
    info.mkdir(parents=True)
    stem = folder.rsplit(".", 1)[0]
    dist_name, _, version = stem.partition("-")
    (info / ("PKG-INFO" if folder.endswith(".egg-info") else "METADATA")).write_text(
        f"Metadata-Version: 2.1\nName: {name or dist_name}\nVersion: {version or '0'}\n")
    if entry_points_txt is not None:
        (info / "entry_points.txt").write_text(entry_points_txt)
    return info


def _as_tuples(eps) -> list[tuple]:
    return [(ep.name, ep.value, ep.group, ep.dist.name, ep.dist.version) for ep in eps]


@pytest.fixture
def sites(tmp_path, monkeypatch):
    """Two folders on sys.path with distributions that exercise importlib.metadata's rules: comments, blank lines,
    attributes and extras, several groups, a lower-priority duplicate of a distribution (ignored), an .egg-info
    folder, a dist-info without entry points, an egg-info FILE, names needing normalisation."""
    first, second = tmp_path / "site1", tmp_path / "site2"
    _dist(first, "edlpipe_scan_a-1.0.dist-info",
          "# a comment\n\n[edlpipe]\n  scan_a = edlpipe_scan_a.plugin  \nscan_attr = edlpipe_scan_a:obj.inner [extra]\n"
          "[console_scripts]\nscan-a = edlpipe_scan_a.cli:main\n[edlpipe_test_other]\nx=y\n")
    _dist(first, "Edlpipe.Scan_B-2.0.dist-info", "[edlpipe]\nscan_b = edlpipe_scan_b\n", name="Edlpipe.Scan_B")
    _dist(first, "edlpipe_scan_c-0.1.egg-info", "[edlpipe]\nscan_c = edlpipe_scan_c\n")
    _dist(first, "edlpipe_scan_noeps-1.0.dist-info", None)
    (first / "edlpipe_scan_file-1.0.egg-info").write_text("Metadata-Version: 1.0\nName: edlpipe_scan_file\n")
    # the same distributions again, later on sys.path: importlib.metadata keeps the first of each name
    _dist(second, "edlpipe_scan_a-0.9.dist-info", "[edlpipe]\nscan_a_old = edlpipe_scan_a_old\n")
    _dist(second, "edlpipe_scan.b-1.0.dist-info", "[edlpipe]\nscan_b_old = edlpipe_scan_b_old\n")
    _dist(second, "edlpipe_scan_d-1.0.dist-info", "[edlpipe]\nscan_d = edlpipe_scan_d\n")
    monkeypatch.syspath_prepend(str(second))
    monkeypatch.syspath_prepend(str(first))
    importlib.invalidate_caches()
    return first, second


@pytest.mark.parametrize("group", GROUPS)
def test_entry_point_scan_equals_importlib_metadata(sites, group):
    fast = _scan_entry_points(group)
    assert fast is not None
    assert _as_tuples(fast) == _as_tuples(md.entry_points(group=group))
    if group == "edlpipe":  # the fixture's distributions are really in it, with the first of each name
        names = [ep.name for ep in fast]
        assert {"scan_a", "scan_attr", "scan_b", "scan_c", "scan_d"} <= set(names)
        assert not {"scan_a_old", "scan_b_old"} & set(names)


def test_entry_point_load_follows_attributes(tmp_path, monkeypatch):
    site = tmp_path / "site"
    site.mkdir()
    (site / "edlpipe_scan_mod.py").write_text("class obj:\n    inner = 42\n")
    _dist(site, "edlpipe_scan_mod-1.0.dist-info", "[edlpipe_test_other]\nv = edlpipe_scan_mod:obj.inner\n"
                                                    "m = edlpipe_scan_mod\nbad = not a reference!\n")
    monkeypatch.syspath_prepend(str(site))
    eps = {ep.name: ep for ep in entry_points("edlpipe_test_other")}
    assert eps["v"].load() == 42 and eps["m"].load() is importlib.import_module("edlpipe_scan_mod")
    with pytest.raises(ValueError, match="not an entry-point reference"):
        eps["bad"].load()
    sys.modules.pop("edlpipe_scan_mod", None)


def test_a_malformed_entry_points_file_names_the_file(tmp_path, monkeypatch):
    site = tmp_path / "site"
    _dist(site, "edlpipe_scan_broken-1.0.dist-info", "[edlpipe]\nno equals sign here\n")
    monkeypatch.syspath_prepend(str(site))
    with pytest.raises(PluginLoadError, match=r"edlpipe_scan_broken-1.0.dist-info/entry_points.txt: malformed line"):
        entry_points("edlpipe")


def test_scan_defers_to_importlib_metadata_where_it_cannot_be_sure(tmp_path, monkeypatch):
    # a zip file on sys.path: importlib.metadata looks inside it
    archive = tmp_path / "plugins.zip"
    with zipfile.ZipFile(archive, "w") as zf:
        zf.writestr("edlpipe_zipped-1.0.dist-info/METADATA", "Metadata-Version: 2.1\nName: edlpipe_zipped\nVersion: 1.0\n")
        zf.writestr("edlpipe_zipped-1.0.dist-info/entry_points.txt", "[edlpipe]\nzipped = edlpipe_zipped\n")
    monkeypatch.syspath_prepend(str(archive))
    assert _scan_entry_points("edlpipe") is None
    assert "zipped" in [ep.name for ep in entry_points("edlpipe")]
    monkeypatch.undo()

    # a finder on sys.meta_path with distributions of its own
    class Finder:
        @staticmethod
        def find_spec(*args, **kwargs):
            return None

        @staticmethod
        def find_distributions(context=None):
            return iter([md.PathDistribution(_dist(tmp_path / "own", "edlpipe_own-1.0.dist-info",
                                                   "[edlpipe]\nown = edlpipe_own\n"))])

    monkeypatch.setattr(sys, "meta_path", [*sys.meta_path, Finder()])
    assert _scan_entry_points("edlpipe") is None
    assert "own" in [ep.name for ep in entry_points("edlpipe")]


def test_a_plugin_installed_after_a_first_scan_is_found(tmp_path, monkeypatch):
    site = tmp_path / "site"
    site.mkdir()
    monkeypatch.syspath_prepend(str(site))
    assert not make_plugin_manager(builtins=False).has_plugin("late")
    (site / "edlpipe_scan_late.py").write_text("from edlpipe import Stage, hookimpl\n\n@hookimpl\n"
                                               "def edlpipe_register_stages():\n    return []\n")
    _dist(site, "edlpipe_scan_late-1.0.dist-info", "[edlpipe]\nlate = edlpipe_scan_late\n")
    assert make_plugin_manager(builtins=False).has_plugin("late")
    sys.modules.pop("edlpipe_scan_late", None)


class _ClassPlugin:
    @hookimpl
    def edlpipe_register_stages(self):
        return []

    @staticmethod
    @hookimpl
    def edlpipe_register_readers():
        return []

    @classmethod
    @hookimpl(tryfirst=True)
    def edlpipe_register_aero_models(cls):
        return []

    @property
    def edlpipe_register_gravity_models(self):  # a descriptor: pluggy never evaluates it, nor do we
        raise AssertionError("evaluated")


def _hookimpls(pm) -> list[tuple]:
    return sorted((name, impl.plugin_name, impl.function.__qualname__, impl.tryfirst, impl.trylast, impl.wrapper,
                   impl.hookwrapper, impl.optionalhook, sorted(impl.opts.items()))
                  for name in dir(pm.hook) if not name.startswith("_")
                  for impl in getattr(pm.hook, name).get_hookimpls())


def test_cheaper_hookimpl_search_finds_exactly_what_pluggy_finds(tmp_path, monkeypatch):
    site = tmp_path / "site"
    site.mkdir()
    (site / "edlpipe_scan_markers.py").write_text(
        "from edlpipe import hookimpl\nimport os\nX = 1\n\n"
        "@hookimpl(specname='edlpipe_register_stages')\ndef renamed():\n    return []\n\n"
        "@hookimpl(trylast=True)\ndef edlpipe_register_readers():\n    return []\n\n"
        "def edlpipe_register_gravity_models():  # not marked: not a hookimpl\n    return []\n\n"
        "class Holder:\n    @staticmethod\n    @hookimpl\n    def edlpipe_register_entry_states():\n"
        "        return []\n\nedlpipe_register_entry_states = Holder.edlpipe_register_entry_states\n"
        "edlpipe_register_vehicle_models = staticmethod(renamed)\n")
    monkeypatch.syspath_prepend(str(site))
    plugins = [importlib.import_module(m) for m in BUILTIN_PLUGINS]
    plugins += [ep.load() for ep in entry_points("edlpipe")]
    plugins += [importlib.import_module("edlpipe_scan_markers"), _ClassPlugin(), _ClassPlugin]
    managers = []
    for cls in (pluggy.PluginManager, _PluginManager):
        pm = cls("edlpipe")
        pm.add_hookspecs(hookspecs)
        for i, plugin in enumerate(plugins):
            pm.register(plugin, name=f"p{i}")
        managers.append(pm)
    assert _hookimpls(managers[0]) == _hookimpls(managers[1])
    assert len(_hookimpls(managers[1])) > len(BUILTIN_PLUGINS)
    sys.modules.pop("edlpipe_scan_markers", None)


def test_cli_imports_a_command_module_only_when_that_command_runs():
    probe = ("import sys\nfrom edlpipe.cli import cli, COMMANDS\n"
             "before = sorted(m for m in sys.modules if m.startswith('edlpipe.cli.'))\n"
             "cli.commands['status']\n"
             "after = sorted(m for m in sys.modules if m.startswith('edlpipe.cli.'))\n"
             "print(before, after)\n")
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True).stdout.split("] [")
    assert out[0] == "[" and "'edlpipe.cli.status'" in out[1] and "export" not in out[1]


def test_every_command_is_listed_under_its_own_name():
    from edlpipe.cli import COMMANDS, cli

    assert sorted(cli.commands) == sorted(COMMANDS) == cli.list_commands(None)
    for name in COMMANDS:
        assert cli.commands[name].name == name
        assert cli.get_command(None, name) is cli.commands[name]
    assert cli.get_command(None, "nope") is None


def test_version_is_the_installed_distribution_version(edl):
    import edlpipe

    assert edlpipe.__version__ == md.version("edlpipe")
    assert edl.invoke("--version").stdout.strip() == f"edlpipe, version {md.version('edlpipe')}"
