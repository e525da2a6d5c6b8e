import math

import pytest
import torch

from camservo.orient.config import OrientNetConfig
from camservo.orient.losses import bin_index, orientation_loss, wrapped_squared_error
from camservo.orient.model import TWO_PI, OrientationNet, bin_centres, circular_expectation


def peaked_logits(angle_rad, n=100, sharpness=50.0):
    d = torch.remainder(bin_centres(n) - angle_rad + math.pi, TWO_PI) - math.pi
    return -sharpness * d * d


@pytest.mark.parametrize("angle", [0.0, 0.01, math.pi, TWO_PI - 0.01, TWO_PI - 1e-4, 1.0])
def test_circular_expectation_at_and_around_the_wrap(angle):
    phi, length = circular_expectation(peaked_logits(angle)[None])
    diff = torch.remainder(phi - angle + math.pi, TWO_PI) - math.pi
    assert abs(float(diff)) < 1e-3
    assert 0.0 <= float(phi) < TWO_PI
    assert float(length) > 0.95


def test_two_bins_either_side_of_zero_average_to_zero_not_pi():
    logits = torch.full((1, 100), -1e4)
    logits[0, 0] = logits[0, 99] = 0.0  # bins centred at +1.8 and -1.8 degrees
    phi, length = circular_expectation(logits)
    assert min(float(phi), TWO_PI - float(phi)) < 1e-4
    assert float(length) == pytest.approx(math.cos(math.pi / 100), abs=1e-4)


def test_uniform_bins_have_no_confidence():
    _, length = circular_expectation(torch.zeros(1, 100))
    assert float(length) < 1e-3


@pytest.mark.parametrize(
    ("phi", "phi_hat"), [(0.05, TWO_PI - 0.05), (TWO_PI - 0.05, 0.05), (1.0, 1.1)]
)
def test_wrapped_error_is_symmetric_across_the_wrap(phi, phi_hat):
    a = wrapped_squared_error(torch.tensor([phi]), torch.tensor([phi_hat]))
    b = wrapped_squared_error(torch.tensor([phi_hat]), torch.tensor([phi]))
    assert float(a) == pytest.approx(float(b), rel=1e-5)
    assert float(a) == pytest.approx(
        min(abs(phi - phi_hat), TWO_PI - abs(phi - phi_hat)) ** 2, rel=1e-5
    )


def test_bin_index_covers_the_circle():
    idx = bin_index(torch.tensor([0.0, TWO_PI - 1e-6, math.pi, -0.01]), 100)
    assert idx.tolist() == [0, 99, 50, 99]


@pytest.mark.parametrize("head", ["bins", "regression", "sincos"])
def test_losses_have_finite_gradients_even_at_the_wrap(head):
    torch.manual_seed(0)
    n_out = {"bins": 100, "regression": 1, "sincos": 2}[head]
    output = torch.randn(8, n_out, requires_grad=True)
    phi = torch.tensor([0.0, 1e-7, TWO_PI - 1e-7, math.pi, 1.0, 2.0, 4.0, 6.0])
    loss = orientation_loss(head, output, phi, alpha=1.0)
    loss.backward()
    assert torch.isfinite(loss) and torch.isfinite(output.grad).all()


@pytest.mark.parametrize(
    ("pooling", "fc_layers", "head", "out"),
    [
        ("avg", 1, "bins", 100),
        ("max", 5, "bins", 100),
        ("avg", 1, "regression", 1),
        ("max", 1, "sincos", 2),
    ],
)
def test_network_variants_shapes(pooling, fc_layers, head, out):
    cfg = OrientNetConfig(
        pretrained=False, pooling=pooling, fc_layers=fc_layers, head=head, crop_px=64
    )
    net = OrientationNet(cfg).eval()
    with torch.no_grad():
        y = net(torch.zeros(2, 3, 64, 64))
        phi, conf = net.decode(y)
    assert y.shape == (2, out)
    assert phi.shape == conf.shape == (2,)


def test_lite0_loads_its_imagenet_weights_offline():
    net = OrientationNet(OrientNetConfig(pretrained=True))
    stem = net.features.net._conv_stem.weight
    assert float(stem.detach().abs().mean()) > 0.05  # trained filters, not a fresh init
    assert net.forward_features(torch.zeros(1, 3, 256, 256)).shape == (1, 1280)
