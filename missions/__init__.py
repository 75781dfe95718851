"""The mission language, its loader and the commands.

Imports nothing: the console scripts (missions/commands/entry.py) must install their signal
handlers before any of the product is imported. OpenCV's decoder limits are set by
``hal/__init__.py``, which every path to OpenCV in the product goes through, and by the entry.
"""
