"""Fine-tuning the embedded model for per-option scoring (``knowno finetune``).

``examples`` turns sampled scenarios into yes/no examples with the deployed prompt and
candidate rule, ``train`` runs LoRA on CPU with checkpoints, ``export`` writes the adapter
as a GGUF that llama.cpp loads. Needs the ``train`` extra (torch, transformers, peft, gguf).
"""
