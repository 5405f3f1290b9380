"""A peft LoRA adapter as a GGUF adapter file that llama.cpp loads (``Llama(lora_path=...)``).

The layout is llama.cpp's own (its ``convert_lora_to_gguf.py``): general.type "adapter",
adapter.type "lora", adapter.lora.alpha, and for every adapted weight ``W`` of the base
GGUF the tensors ``W.lora_a`` (rank x in) and ``W.lora_b`` (out x rank); llama.cpp scales
``B @ A`` by alpha / rank as peft does. Names are mapped with gguf-py's tensor name map.
"""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np

ARCH = "gemma3"


def adapter_tensors(state: dict, n_layers: int) -> dict:
    """GGUF tensor name -> float16 array, from a peft state dict (get_peft_model_state_dict)."""
    out = {name: state[key].detach().float().numpy().astype(np.float16)
           for key, name in gguf_names(state, n_layers).items()}
    if not out:
        raise ValueError("the state dict holds no LoRA tensors")
    return out


def gguf_names(state: dict, n_layers: int) -> dict[str, str]:
    """peft state-dict key -> GGUF adapter tensor name, for every LoRA tensor."""
    import gguf

    names = gguf.get_tensor_name_map(gguf.MODEL_ARCH.GEMMA3, n_layers)
    out = {}
    for key in state:
        for part, suffix in ((".lora_A.weight", "lora_a"), (".lora_B.weight", "lora_b")):
            if key.endswith(part):
                hf = key.removeprefix("base_model.model.").removesuffix(part)
                base = names.get_name(hf + ".weight", try_suffixes=(".weight",))
                if base is None:
                    raise ValueError(f"no GGUF tensor for adapted weight {hf}")
                out[key] = f"{base}.{suffix}"
    return out


def load_adapter(model, path: Path) -> None:
    """Set the peft ``model``'s LoRA weights from a GGUF adapter (``export_adapter``'s
    inverse; same rank and target modules), to continue training from it."""
    import gguf
    import torch
    from peft import get_peft_model_state_dict, set_peft_model_state_dict

    n_layers = model.get_base_model().config.num_hidden_layers
    state = get_peft_model_state_dict(model)
    tensors = {t.name: t for t in gguf.GGUFReader(str(path)).tensors}
    loaded = {}
    for key, name in gguf_names(state, n_layers).items():
        if name not in tensors:
            raise ValueError(f"{path}: no tensor {name}")
        array = np.asarray(tensors[name].data, dtype=np.float32).reshape(state[key].shape)
        loaded[key] = torch.from_numpy(array.copy())
    set_peft_model_state_dict(model, loaded)


def export_adapter(model, alpha: float, path: Path) -> Path:
    """Write the peft ``model``'s adapter to ``path`` (atomically)."""
    import gguf
    from peft import get_peft_model_state_dict

    n_layers = model.get_base_model().config.num_hidden_layers
    tensors = adapter_tensors(get_peft_model_state_dict(model), n_layers)
    tmp = path.with_name(path.name + ".tmp")
    writer = gguf.GGUFWriter(str(tmp), arch=ARCH)
    writer.add_type(gguf.GGUFType.ADAPTER)
    writer.add_string(gguf.Keys.Adapter.TYPE, "lora")
    writer.add_float32(gguf.Keys.Adapter.LORA_ALPHA, float(alpha))
    for name, array in sorted(tensors.items()):
        writer.add_tensor(name, array)
    writer.write_header_to_file()
    writer.write_kv_data_to_file()
    writer.write_tensors_to_file()
    writer.close()
    os.replace(tmp, path)
    return path
