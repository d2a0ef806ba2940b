"""Each test starts from an empty factory scene with the Mend add-on registered."""

import bpy
import pytest

import mend


@pytest.fixture(autouse=True)
def mend_addon():
    bpy.ops.wm.read_factory_settings(use_empty=True)
    mend.register()
    yield
    mend.unregister()
