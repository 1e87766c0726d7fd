"""Plugin loading (built-in, entry points, broken ones) and format lookup."""

from __future__ import annotations

import re
import sys
from pathlib import Path

import numpy as np
import pytest

import motionconv
from motionconv import UnknownFormatError
from motionconv.commands.main import main
from motionconv.io import plugins

from ..support import ROOT


def install_plugin(tmp_path: Path, module: str, code: str, monkeypatch) -> None:
    """Install a plugin for real as far as importlib.metadata sees it: the module and a
    .dist-info with its entry point, on sys.path."""
    site = tmp_path / "site"
    site.mkdir(exist_ok=True)
    (site / f"{module}.py").write_text(code, encoding="utf-8")
    dist = site / f"{module}-1.0.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {module}\nVersion: 1.0\n")
    (dist / "entry_points.txt").write_text(
        f"[motionconv.plugins]\n{module.removeprefix('motionconv_')} = {module}\n"
    )
    monkeypatch.syspath_prepend(str(site))
    monkeypatch.delitem(sys.modules, module, raising=False)
    plugins.reset()


def example_plugin_code() -> str:
    text = (ROOT / "docs" / "writing-a-plugin.md").read_text(encoding="utf-8")
    return re.search(r"```python\n(.*?)```", text, re.S).group(1)


def test_documented_example_plugin_installs_and_converts(tmp_path, monkeypatch, corpus):
    install_plugin(tmp_path, "motionconv_rootcsv", example_plugin_code(), monkeypatch)
    names = [f.name for f in motionconv.formats()]
    assert "rootcsv" in names and "bvh" in names
    src = corpus / "bvh_anim-rust" / "test_simple.bvh"
    out = tmp_path / "root.rootcsv"
    motionconv.convert(src, out)
    xyz = np.loadtxt(out, delimiter=",", ndmin=2)
    bvh = motionconv.read(src)
    root_world = motionconv.ops.forward_kinematics(bvh)[0][:, 0]
    np.testing.assert_allclose(xyz, root_world, atol=1e-6)
    back = motionconv.read(out, fps=bvh.fps)
    assert back.frame_count == bvh.frame_count


def test_broken_plugin_is_reported_and_others_keep_working(tmp_path, monkeypatch, capsys):
    install_plugin(
        tmp_path, "motionconv_broken", "raise ImportError('needs libfoo')\n", monkeypatch
    )
    assert main(["plugins"]) == 0
    out = capsys.readouterr().out
    assert re.search(r"broken .*FAILED: ImportError: needs libfoo", out)
    assert re.search(r"bvh .*built-in", out)
    assert "bvh" in [f.name for f in motionconv.formats()]


def hook_code(hook: str, body: str) -> str:
    """Source of a plugin module with one hook implementation taking ``register``."""
    return f"from motionconv import hookimpl\n@hookimpl\ndef {hook}(register):\n    {body}\n"


def test_plugin_whose_hook_raises_is_skipped(tmp_path, monkeypatch, capsys):
    code = hook_code("motionconv_register_formats", "raise RuntimeError('bad registration')")
    install_plugin(tmp_path, "motionconv_badhook", code, monkeypatch)
    names = [f.name for f in motionconv.formats()]
    assert "bvh" in names and "arkit" in names
    main(["plugins"])
    assert "FAILED: RuntimeError: bad registration" in capsys.readouterr().out


def test_misspelt_hook_is_reported(tmp_path, monkeypatch, capsys):
    code = hook_code("motionconv_register_format", "pass")  # misspelt: no "s"
    install_plugin(tmp_path, "motionconv_typo", code, monkeypatch)
    main(["plugins"])
    assert re.search(r"typo .*FAILED: .*motionconv_register_format", capsys.readouterr().out)


def test_lookup_by_extension_is_case_insensitive(tmp_path, corpus):
    src = corpus / "bvh_anim-rust" / "test_simple.bvh"
    upper = tmp_path / "WALK.BVH"
    upper.write_bytes(src.read_bytes())
    assert motionconv.read(upper).skeleton.joint_count == 2


def test_unknown_format_lists_known_formats(tmp_path):
    path = tmp_path / "x.unknownext"
    path.write_text("hello")
    with pytest.raises(UnknownFormatError, match=r"known formats: .*bvh"):
        motionconv.read(path)
    with pytest.raises(UnknownFormatError, match="known formats"):
        motionconv.read(path, format="nosuchformat")


def test_content_sniffing_beats_the_extension(tmp_path, monkeypatch, corpus):
    code = (
        "from motionconv import FormatSpec, hookimpl\n"
        "@hookimpl\n"
        "def motionconv_register_formats(register):\n"
        "    register(FormatSpec(name='sniffy', extensions=('.bvh',),\n"
        "        reader=lambda path: 1/0, sniff=lambda head: head.startswith(b'SNIFFY')))\n"
    )
    install_plugin(tmp_path, "motionconv_sniffy", code, monkeypatch)
    reg = plugins.registry()
    ordinary = corpus / "bvh_anim-rust" / "test_simple.bvh"
    assert reg.for_reading(ordinary).name == "bvh"
    special = tmp_path / "special.bvh"
    special.write_bytes(b"SNIFFY data")
    assert reg.for_reading(special).name == "sniffy"


def test_import_motionconv_loads_no_plugin_or_heavy_library():
    import subprocess

    code = (
        "import sys, motionconv; "
        "bad = [m for m in ('pxr', 'pygltflib', 'trimesh', 'scipy', 'motionconv_bvh') "
        "if m in sys.modules]; print(bad)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_a_missing_optional_library_is_a_clear_error(tmp_path, monkeypatch, corpus):
    import builtins

    real_import = builtins.__import__

    def no_pxr(name, *args, **kwargs):
        if name == "pxr" or name.startswith("pxr."):
            raise ModuleNotFoundError("No module named 'pxr'", name="pxr")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_pxr)
    # as in a fresh process without usd-core: the writer module is imported anew
    monkeypatch.delitem(sys.modules, "motionconv_usd.writer", raising=False)
    motion = motionconv.read(corpus / "bvh_anim-rust" / "test_simple.bvh")
    from motionconv.io.install import pip_install

    with pytest.raises(
        motionconv.MotionConvError,
        match=r"usd format needs the pxr module: " + re.escape(pip_install("usd")),
    ):
        motionconv.write(motion, tmp_path / "x.usda")
    assert not list(tmp_path.iterdir())


def test_install_hints_fit_where_motionconv_was_installed(monkeypatch):
    from motionconv.io import install

    install._source.cache_clear()
    monkeypatch.setattr(install, "_source", lambda: ("/home/me/motionconv", True))
    assert install.pip_install("usd") == "pip install -e '/home/me/motionconv[usd]'"
    monkeypatch.setattr(install, "_source", lambda: ("/home/me/motionconv", False))
    assert install.pip_install("usd") == "pip install '/home/me/motionconv[usd]'"
    monkeypatch.setattr(install, "_source", lambda: (None, False))
    assert install.pip_install("usd") == "pip install 'motionconv[usd]'"


def test_this_checkouts_install_hint_names_its_folder():
    from motionconv.io import install

    install._source.cache_clear()
    hint = install.pip_install("usd")
    root = Path(__file__).resolve().parents[2]
    # Installed from this checkout (the README's commands): the hint names its folder.
    assert hint.endswith(f"'{root}[usd]'") or hint == "pip install 'motionconv[usd]'"


def test_built_in_plugins_are_found_through_their_entry_points(capsys):
    host = plugins.host()
    built_in = {p.name: p for p in host.plugins if p.source == "built-in"}
    assert set(built_in) == {"bvh", "arkit", "usd", "gltf", "fbx", "vmc", "smpl"}
    text = (ROOT / "pyproject.toml").read_text()
    for name, info in built_in.items():
        assert f'{name} = "{info.module}"' in text  # the same entry points as any plugin's


@pytest.mark.parametrize(
    "value, expected",
    [("bvh", {"bvh"}), ("bvh, gltf", {"bvh", "gltf"}), ("none", set()), ("", set())],
)
def test_an_environment_variable_restricts_or_disables_plugins(monkeypatch, value, expected):
    monkeypatch.setenv("MOTIONCONV_PLUGINS", value)
    plugins.reset()
    assert {f.name for f in motionconv.formats()} == expected


def test_plugin_commands_work_with_debug_before_them(tmp_path, monkeypatch, capsys):
    code = (
        "from motionconv import hookimpl\n"
        "@hookimpl\n"
        "def motionconv_add_commands(subparsers):\n"
        "    p = subparsers.add_parser('hello', parents=[subparsers.motionconv_common])\n"
        "    p.set_defaults(func=lambda args: print('hello', args.debug) or 0)\n"
    )
    install_plugin(tmp_path, "motionconv_hello", code, monkeypatch)
    assert main(["--debug", "hello"]) == 0
    assert main(["hello", "--debug"]) == 0
    assert main(["hello"]) == 0
    assert capsys.readouterr().out.split("\n")[:3] == ["hello True", "hello True", "hello False"]


def test_the_package_ships_its_type_information():
    assert (ROOT / "core" / "motionconv" / "py.typed").is_file()


@pytest.mark.parametrize(
    "options, match",
    [
        ({"max_gap": -1}, "max_gap.*>= 0"),
        ({"fps": 0}, "fps.*> 0"),
        ({"smooth_min_cutoff": 0}, "smooth_min_cutoff.*> 0"),
        ({"fps": "nan"}, "finite"),
        ({"joints": "TRACKED"}, None),
    ],
)
def test_option_ranges_are_checked_once_by_the_option_table(tmp_path, options, match):
    from motionconv_arkit.synthetic import Performance, timestamps, write_capture

    capture = write_capture(tmp_path / "c.jsonl", Performance(seed=0), timestamps(0.2, 60.0))
    if match is None:
        assert motionconv.read(capture, **options).meta["joint_set"] == "tracked"
        return
    with pytest.raises(motionconv.OptionError, match=match):
        motionconv.read(capture, **options)


def test_readers_and_writers_hold_no_defaults_of_their_own():
    import inspect

    for spec in motionconv.formats():
        for fn, options in ((spec.reader, spec.read_options), (spec.writer, spec.write_options)):
            if fn is None or not isinstance(fn, str):
                continue
            func = spec.load_reader() if fn is spec.reader else spec.load_writer()
            params = inspect.signature(func).parameters
            takes_all = any(p.kind is p.VAR_KEYWORD for p in params.values())
            for option in options:
                if option.name not in params:
                    assert takes_all, f"{spec.name}: {func.__name__} does not take {option.name}"
                    continue
                assert params[option.name].default is inspect.Parameter.empty, (
                    f"{spec.name}: {func.__name__}({option.name}=...) repeats a default"
                )


def test_a_plugin_of_commands_alone_says_so(capsys):
    """The VMC plugin adds ``record`` and ``play`` and no format: ``plugins`` says so."""
    from motionconv.commands.main import main

    assert main(["plugins"]) == 0
    line = next(x for x in capsys.readouterr().out.splitlines() if x.startswith("vmc"))
    assert "motionconv_vmc: no formats (commands only" in line
    with pytest.raises(SystemExit):
        main(["--help"])
    said = capsys.readouterr().out
    assert "record" in said and "play" in said
