"""Mend's compiled core for the Blender extension: the add-on imports ``mend_native._native``
when its own folder has no ``_native`` module (see addon/mend/__init__.py)."""
