"""ModelNet checkpoint mapping, with a synthetic yanx27-style file built here."""

import numpy as np
import pytest
import torch
from torch import nn

from paintnet.errors import InputError
from paintnet.model.build import ModelConfig, build_model, load_modelnet_encoder


def _yanx27_state(widths=((3, 64, 64, 128), (131, 128, 128, 256), (259, 256, 512, 1024))):
    """State dict with the yanx27 SSG names: 1x1 Conv2d + BatchNorm2d per MLP layer."""
    g = torch.Generator().manual_seed(0)
    state = {}
    for lv, dims in enumerate(widths, start=1):
        for i, (a, b) in enumerate(zip(dims, dims[1:])):
            conv, bn = nn.Conv2d(a, b, 1), nn.BatchNorm2d(b)
            with torch.no_grad():
                conv.weight.copy_(torch.randn(b, a, 1, 1, generator=g))
                bn.running_mean.copy_(torch.randn(b, generator=g))
                bn.running_var.copy_(torch.rand(b, generator=g) + 0.5)
                bn.weight.copy_(torch.rand(b, generator=g))
            for k, v in conv.state_dict().items():
                state[f"sa{lv}.mlp_convs.{i}.{k}"] = v
            for k, v in bn.state_dict().items():
                state[f"sa{lv}.mlp_bns.{i}.{k}"] = v
    state["fc1.weight"] = torch.zeros(512, 1024)  # classifier: ignored
    return state


def test_synthetic_modelnet_checkpoint_loads(tmp_path):
    state = _yanx27_state()
    path = tmp_path / "best_model.pth"
    torch.save(
        {
            "epoch": 199,
            "instance_acc": np.float64(0.9253),  # numpy scalars, as in the public file
            "class_acc": np.float32(0.8917),
            "model_state_dict": state,
            "optimizer_state_dict": {},
        },
        path,
    )
    model = build_model(ModelConfig(num_segments=4, hidden=(32, 32)))
    loaded = load_modelnet_encoder(model, path)
    assert len(loaded) == 9 * 7  # 9 layers x (weight, bias + 5 BN tensors)
    enc = model.encoder
    torch.testing.assert_close(
        enc.sa2.mlp.layers[1].linear.weight, state["sa2.mlp_convs.1.weight"][:, :, 0, 0]
    )
    torch.testing.assert_close(
        enc.sa3.mlp.layers[2].bn.running_var, state["sa3.mlp_bns.2.running_var"]
    )
    # the Linear+BN1d encoder computes what the Conv2d+BN2d original computes
    enc.eval()
    x = torch.randn(2, 5, 7, 3)
    conv, bn = nn.Conv2d(3, 64, 1), nn.BatchNorm2d(64)
    conv.load_state_dict(
        {
            k[len("sa1.mlp_convs.0.") :]: v
            for k, v in state.items()
            if k.startswith("sa1.mlp_convs.0.")
        }
    )
    bn.load_state_dict(
        {k[len("sa1.mlp_bns.0.") :]: v for k, v in state.items() if k.startswith("sa1.mlp_bns.0.")}
    )
    bn.eval()
    ref = torch.relu(bn(conv(x.permute(0, 3, 2, 1)))).permute(0, 3, 2, 1)
    got = enc.sa1.mlp.layers[0](x.reshape(-1, 3)).reshape(2, 5, 7, 64)
    torch.testing.assert_close(got, ref, rtol=1e-4, atol=1e-4)


def test_plain_state_dict_and_mismatch(tmp_path):
    path = tmp_path / "plain.pt"
    torch.save({f"module.{k}": v for k, v in _yanx27_state().items()}, path)
    model = build_model(ModelConfig(num_segments=4, hidden=(32, 32)))
    assert load_modelnet_encoder(model, path)
    small = build_model(ModelConfig(num_segments=4, hidden=(32, 32)).with_encoder("small"))
    with pytest.raises(InputError, match="does not fit"):
        load_modelnet_encoder(small, path)
    with pytest.raises(InputError, match="not found"):
        load_modelnet_encoder(model, tmp_path / "missing.pth")


def test_unsafe_pickle_is_refused(tmp_path):
    path = tmp_path / "evil.pth"
    torch.save({"model_state_dict": {}, "obj": _Unsafe()}, path)
    with pytest.raises(InputError, match="safely"):
        load_modelnet_encoder(build_model(ModelConfig(num_segments=4, hidden=(8, 8))), path)


class _Unsafe:
    pass


def test_numpy1_pickled_scalars_load(tmp_path, monkeypatch):
    """The public file was pickled under numpy 1.x: its scalars name numpy.core.multiarray.scalar."""
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        import numpy.core.multiarray as old_multiarray

    def scalar(*args):  # stand-in whose pickled name is the numpy-1.x one
        raise AssertionError("never called while saving")

    scalar.__module__, scalar.__qualname__ = "numpy.core.multiarray", "scalar"
    monkeypatch.setattr(old_multiarray, "scalar", scalar, raising=False)

    class OldScalar:
        def __reduce__(self):
            return scalar, (np.dtype("float64"), np.float64(0.9253).tobytes())

    path = tmp_path / "numpy1.pth"
    torch.save({"model_state_dict": _yanx27_state(), "instance_acc": OldScalar()}, path)
    monkeypatch.undo()
    model = build_model(ModelConfig(num_segments=4, hidden=(32, 32)))
    assert len(load_modelnet_encoder(model, path)) == 63
