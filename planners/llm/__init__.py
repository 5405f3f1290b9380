"""The LLM side of KnowNo: backends (``backends``), prompt data (``prompts/``), option
generation and grounding (``options``), the action grammar (``grammar``), MCQA scoring and
the baselines (``mcqa``), and help questions (``questions``)."""
