"""Reading the mirrored crop too: the average of a crop's heading and its mirror's."""

import math

import pytest
import torch

from camservo.orient.config import OrientNetConfig, OrientTrainConfig
from camservo.orient.dataset import mirrored_phi
from camservo.orient.estimator import heading_meta, load_checkpoint
from camservo.orient.model import TWO_PI, OrientationNet, circular_expectation

NET = {"pretrained": False, "crop_px": 32}


def _net(**fields) -> OrientationNet:
    """A network whose output is a fixed random linear map of the crop: sure, biased, and
    varied readings (an untrained backbone reads every crop alike)."""
    torch.manual_seed(0)
    net = OrientationNet(OrientNetConfig(**NET, **fields)).eval()
    outputs = {"bins": net.cfg.n_bins, "regression": 1, "sincos": 2}[net.cfg.head]
    weight, bias = torch.randn(3 * 32 * 32, outputs) / 8, torch.randn(outputs)
    net.forward = lambda x: x.flatten(1) @ weight + bias
    return net


def _angle_deg(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    return torch.rad2deg((torch.remainder(a - b + math.pi, TWO_PI) - math.pi).abs())


def test_the_heading_is_the_mean_of_the_crops_and_its_mirrors_bin_distributions():
    net, x = _net(), torch.rand(5, 3, 32, 32)
    with torch.no_grad():
        phi, conf = net.heading(x)
        p = torch.softmax(net(x), -1)
        n = p.shape[-1]
        mirrored = torch.softmax(net(x.flip(-1)), -1)[:, [(n // 2 - 1 - k) % n for k in range(n)]]
        want_phi, want_conf = circular_expectation(torch.log((p + mirrored) / 2))
    assert _angle_deg(phi, want_phi).max() < 1e-3
    assert torch.allclose(conf, want_conf, atol=1e-5)


@pytest.mark.parametrize("head", ["bins", "sincos", "regression"])
def test_a_mirrored_crop_reads_as_the_mirror_of_the_crops_heading(head):
    # Averaging a crop with its mirror makes the reading exactly mirror-equivariant,
    # whatever bias the network has: a bias that mirrors with the picture cancels.
    net, x = _net(head=head), torch.rand(4, 3, 32, 32)
    with torch.no_grad():
        phi, conf = net.heading(x)
        phi_m, conf_m = net.heading(x.flip(-1))
        plain, _ = net.decode(net(x))
        plain_m, _ = net.decode(net(x.flip(-1)))
    assert _angle_deg(phi_m, mirrored_phi(phi)).max() < 1e-3
    assert torch.allclose(conf, conf_m, atol=1e-5) and (conf <= 1).all()
    assert _angle_deg(plain_m, mirrored_phi(plain)).max() > 1e-2  # untrained: not by itself


def test_off_it_reads_the_crop_alone():
    net, x = _net(mirror_average=False), torch.rand(3, 3, 32, 32)
    with torch.no_grad():
        read, decoded = net.heading(x), net.decode(net(x))
    assert all(torch.equal(a, b) for a, b in zip(read, decoded, strict=True))


def test_a_robot_that_does_not_mirror_reads_no_mirror():
    assert OrientTrainConfig(mirror=False, net=NET).net.mirror_average is False
    assert OrientTrainConfig(net=NET).net.mirror_average is True
    # a config written back spells the default out; mirror: false still turns it off
    written = OrientTrainConfig(net=NET).model_dump()
    assert OrientTrainConfig(**{**written, "mirror": False}).net.mirror_average is False
    given = OrientNetConfig(**NET)  # a config object, its default unchanged
    assert OrientTrainConfig(mirror=False, net=given).net.mirror_average is False


def test_an_older_checkpoint_reads_one_crop_as_it_was_validated(tmp_path):
    net = _net()
    config = net.cfg.model_dump()
    del config["mirror_average"]
    torch.save({"config": config, "state_dict": net.state_dict()}, tmp_path / "old.pt")
    loaded = load_checkpoint(tmp_path / "old.pt")
    assert loaded.cfg.mirror_average is False
    assert heading_meta(loaded.cfg).mirror_average is False
