"""knee_drake: an open 3D knee-joint simulator built on Drake.

Models are data (``sdf/<anatomy>/``), force elements are Drake systems
(:mod:`knee_drake.systems.ligaments`), experiments are named scenarios (``scenarios/*.yaml``)
run by the ``knee-drake`` CLI (:mod:`knee_drake.app.cli`).
"""

__version__ = "0.1.0"
