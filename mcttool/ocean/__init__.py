"""mcttool.ocean"""
