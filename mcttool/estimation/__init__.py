"""mcttool.estimation"""
