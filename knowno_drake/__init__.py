"""knowno_drake"""
