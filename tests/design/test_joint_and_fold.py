"""Designs the laser cannot cut as modelled: sample points inside the united
central joint, and outlines whose inner edge folds over itself."""

import numpy as np
import pytest

from studio.design.central import CentralDesign
from studio.design.errors import DesignError
from studio.design.ribbons import build_central, outline_fold


def test_a_sample_point_inside_the_central_joint_is_refused():
    with pytest.raises(DesignError, match="inside the central joint"):
        build_central(CentralDesign(surface="hemisphere", points=((1.0, -1.0),)))


def test_no_joint_check_without_a_uniform_centre():
    b = build_central(CentralDesign(surface="hemisphere", points=((1.0, -1.0),),
                                    central_fraction=0.0))
    assert b.ribbons[0].Ls > 0


def test_outline_fold_on_an_arc():
    # an arc of radius 2 mm: a 3 mm wide strip is fine (|K1| w/2 = 0.75), a
    # 4 mm one cusps its inner edge (= 1)
    S = np.linspace(0.0, 3.0, 301)
    psi = S / 2.0
    assert outline_fold(S, psi, np.full_like(S, 3.0)) is None
    msg = outline_fold(S, psi, np.full_like(S, 4.0))
    assert msg is not None and "folds over" in msg and "radius of curvature 2 mm" in msg


def test_valid_curved_designs_pass_both_checks():
    b = build_central(CentralDesign(surface="hemisphere", points=((5.0, -15.0),)))
    r = b.ribbons[0]
    assert np.max(np.abs(r.target.kappa1) * r.target.width / 2) < 0.9
