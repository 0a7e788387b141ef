"""mcttool.planning"""
