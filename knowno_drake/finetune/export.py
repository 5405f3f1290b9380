"""A peft LoRA adapter as a GGUF adapter file that llama.cpp loads (``Llama(lora_path=...)``).

The layout is llama.cpp's own (its ``convert_lora_to_gguf.py``): general.type "adapter",
adapter.type "lora", adapter.lora.alpha, and for every adapted weight ``W`` of the base
GGUF the tensors ``W.lora_a`` (rank x in) and ``W.lora_b`` (out x rank); llama.cpp scales
``B @ A`` by alpha / rank as peft does. Names are mapped with gguf-py's tensor name map.
"""
from __future__ import annotations

import os
from pathlib import Path

ARCH = "gemma3"


def adapter_tensors(state: dict, n_layers: int) -> dict:
    """GGUF tensor name -> float16 array, from a peft state dict (get_peft_model_state_dict)."""
    import gguf
    import numpy as np

    names = gguf.get_tensor_name_map(gguf.MODEL_ARCH.GEMMA3, n_layers)
    out = {}
    for key, tensor in state.items():
        for part, suffix in ((".lora_A.weight", "lora_a"), (".lora_B.weight", "lora_b")):
            if key.endswith(part):
                hf = key.removeprefix("base_model.model.").removesuffix(part)
                base = names.get_name(hf + ".weight", try_suffixes=(".weight",))
                if base is None:
                    raise ValueError(f"no GGUF tensor for adapted weight {hf}")
                out[f"{base}.{suffix}"] = tensor.detach().float().numpy().astype(np.float16)
    if not out:
        raise ValueError("the state dict holds no LoRA tensors")
    return out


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
