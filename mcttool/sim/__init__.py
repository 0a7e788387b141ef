"""mcttool.sim"""
