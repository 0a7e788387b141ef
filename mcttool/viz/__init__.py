"""mcttool.viz"""
