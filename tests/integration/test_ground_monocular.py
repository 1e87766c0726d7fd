"""Issue 35: ``--ground monocular`` grounds any file as a one-camera capture. A video mocap
app's BVH or FBX says nothing of how it was made, so no reader marks it monocular: ``on``
keeps its floor (a studio take's treatment) and its float and bob stay. ``monocular`` gives
it what ``auto`` gives an ARKit take."""

from __future__ import annotations

import numpy as np
import pytest

import motionconv

from ..monocular import monocular, root_height_errors, studio
from ..support import CMU, CORPUS, EXAMPLE, read

WALK01 = CORPUS / "bvh-toolbox" / "walk01.bvh"
SOURCES = {"cmu 01_01": CMU, "walk01": WALK01, "the synthetic walk": EXAMPLE}


def noisy_file(tmp_path, name: str, seed: int):
    """A clean take made monocular and written as a BVH file: the mark is lost, as it is
    in every video mocap export."""
    clean = studio(read(SOURCES[name]))
    path = tmp_path / "noisy.bvh"
    motionconv.write(monocular(clean, seed), path)
    assert motionconv.ground(read(path), "auto")[1].skipped == "not monocular"
    return clean, path


@pytest.mark.parametrize("name", sorted(SOURCES))
@pytest.mark.parametrize("seed", [4, 5])
def test_convert_with_ground_monocular_stands_a_one_camera_file_on_the_floor(
    tmp_path, capsys, name, seed
):
    from motionconv.commands.main import main

    clean, noisy = noisy_file(tmp_path, name, seed)
    out = tmp_path / "out.bvh"
    assert main(["convert", str(noisy), str(out), "--ground", "monocular"]) == 0
    assert "grounded (monocular): " in capsys.readouterr().err
    at_contacts, overall = root_height_errors(clean, read(out))
    assert at_contacts < 0.02 and overall < 0.04, (at_contacts, overall)
    # the studio mode leaves such a file floating: it keeps the take's own floor
    studio_out = tmp_path / "studio.bvh"
    assert main(["convert", str(noisy), str(studio_out), "--ground", "on"]) == 0
    assert "grounded (studio): " in capsys.readouterr().err
    assert root_height_errors(clean, read(studio_out))[1] > 0.05


def test_every_way_of_asking_gives_the_same_file(tmp_path):
    from motionconv.commands.main import main
    from motionconv_bvh.cli import main as motion2bvh

    _, noisy = noisy_file(tmp_path, "walk01", 0)
    outs = [tmp_path / f"{k}.bvh" for k in range(4)]
    assert main(["convert", str(noisy), str(outs[0]), "--ground", "monocular", "-q"]) == 0
    assert main(["convert", str(noisy), str(outs[1]), "-w", "ground=monocular", "-q"]) == 0
    assert motion2bvh([str(noisy), str(outs[2]), "--ground", "monocular", "-q"]) == 0
    motionconv.write(motionconv.ground(read(noisy), "monocular")[0], outs[3])
    assert len({o.read_bytes() for o in outs}) == 1
    assert outs[0].read_bytes() != noisy.read_bytes()


def test_the_report_says_which_mode_ran():
    clean = studio(read(WALK01))
    assert motionconv.ground(clean, "on")[1].line().startswith("grounded (studio): ")
    assert motionconv.ground(clean, "monocular")[1].line().startswith("grounded (monocular): ")
    assert motionconv.ground(read(EXAMPLE), "on")[1].mode == "monocular"  # marked by its reader
