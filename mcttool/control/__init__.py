"""mcttool.control"""
