"""DySample (paper Eq. 1) and dynamic convolution (Chen et al. 2020) against independent references."""
import pytest
import torch
import torch.nn.functional as F

from socialtrack_plugins.detector.flops import count_macs
from socialtrack_plugins.detector.layers import DynamicConv2d, DySample


@pytest.mark.parametrize("scale,groups,hw", [(2, 4, (5, 7)), (2, 1, (8, 8)), (4, 2, (3, 6))])
def test_dysample_zero_offset_is_bilinear_align_corners_false(scale, groups, hw):
    torch.manual_seed(0)
    x = torch.randn(2, 8, *hw)
    m = DySample(8, scale, groups)
    zero = torch.zeros(2, 2 * groups * scale * scale, *hw)
    ref = F.interpolate(x, scale_factor=scale, mode="bilinear", align_corners=False)
    torch.testing.assert_close(m(x, zero), ref, atol=1e-5, rtol=1e-5)
    # and it is NOT the align_corners=True convention
    other = F.interpolate(x, scale_factor=scale, mode="bilinear", align_corners=True)
    assert (m(x, zero) - other).abs().max() > 1e-2


def test_dysample_offset_moves_samples():
    """An offset of +1 input pixel in x samples the next column (interior output columns)."""
    torch.manual_seed(1)
    x = torch.randn(1, 4, 6, 9)
    m = DySample(4, 2, 1)
    off = torch.zeros(1, 2 * 4, 6, 9)
    off[:, :4] = 1.0  # x-offsets of every sub-pixel
    up = F.interpolate(x, scale_factor=2, mode="bilinear", align_corners=False)
    y = m(x, off)
    torch.testing.assert_close(y[..., 1:-3], up[..., 3:-1], atol=1e-5, rtol=1e-5)


def test_dysample_initial_offsets_small_and_learned():
    m = DySample(8, 2, 4)
    x = torch.randn(1, 8, 6, 6)
    ref = F.interpolate(x, scale_factor=2, mode="bilinear", align_corners=False)
    assert (m(x) - ref).abs().max() < 0.05  # std-1e-3 init: close to bilinear, but offsets are input-dependent
    m(x).sum().backward()
    assert m.offset.weight.grad is not None and m.offset.weight.grad.abs().sum() > 0
    with pytest.raises(ValueError, match="divisible"):
        DySample(6, 2, 4)


def test_dynamic_conv_equals_per_sample_aggregated_kernel():
    torch.manual_seed(0)
    m = DynamicConv2d(6, 10, 3, 2, num_kernels=4, temperature=1.0, bias=True)
    with torch.no_grad():
        m.bias.normal_()
    x = torch.randn(3, 6, 11, 9)
    y = m(x)
    pi = m.attention(x)
    torch.testing.assert_close(pi.sum(1), torch.ones(3))
    for b in range(3):  # reference: an ordinary conv per sample with sum_k pi_k W_k, sum_k pi_k b_k
        w = (pi[b].view(4, 1, 1, 1, 1) * m.weight).sum(0)
        bias = (pi[b].view(4, 1) * m.bias).sum(0)
        torch.testing.assert_close(y[b : b + 1], F.conv2d(x[b : b + 1], w, bias, 2, 1), atol=1e-5, rtol=1e-5)
    assert y.shape == (3, 10, 6, 5)


def test_dynamic_conv_temperature():
    torch.manual_seed(0)
    m = DynamicConv2d(8, 8, 3, 1, num_kernels=4, temperature=1e6)
    x = torch.randn(2, 8, 5, 5) * 10
    torch.testing.assert_close(m.attention(x), torch.full((2, 4), 0.25), atol=1e-4, rtol=0)
    z = m.fc2(torch.relu(m.fc1(x.mean((2, 3), keepdim=True)))).flatten(1)  # independent pooled-FC logits
    for t in (0.5, 1.0, 30.0):
        m.temperature = t
        torch.testing.assert_close(m.attention(x), torch.softmax(z / t, 1))
    with pytest.raises(ValueError):
        DynamicConv2d(4, 4, num_kernels=0)


def test_mac_counter_analytic():
    conv = torch.nn.Conv2d(3, 16, 3, 2, 1)
    assert count_macs(conv, torch.zeros(1, 3, 32, 32)) == 16 * 16 * 16 * 3 * 9
    dyn = DynamicConv2d(8, 16, 3, 1, num_kernels=4)
    hid = dyn.fc1.out_channels
    expect = 16 * 10 * 10 * 8 * 9 + 4 * 16 * 8 * 9 + (8 * hid + hid * 4)
    assert count_macs(dyn, torch.zeros(1, 8, 10, 10)) == expect
    dys = DySample(8, 2, 4)
    assert count_macs(dys, torch.zeros(1, 8, 5, 5)) == 5 * 5 * 8 * (2 * 4 * 4) + 4 * 8 * 10 * 10
