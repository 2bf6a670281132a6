"""The motion tests' juice-box scene, shared with the collision tests."""

from ..motion.conftest import juice_box, scene_q, table_box, table_plane  # noqa: F401
