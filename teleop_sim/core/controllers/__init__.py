"""Controller families. Each module registers one ``[controller] kind`` (see registry.py).

The site-controller protocol is in :mod:`teleop_sim.core.controllers.base`.
"""
