"""planners/llm"""
