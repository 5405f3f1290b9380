"""planners/motion"""
