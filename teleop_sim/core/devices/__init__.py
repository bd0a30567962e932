"""Devices at the master: the interface, the virtual coupling and the device kinds.

- :mod:`.base`: :class:`Device` (``info``, ``open``/``close``, ``read`` → :class:`HandleState`,
  ``command(force)``), :class:`DeviceInfo`, :func:`saturate`;
- :mod:`.coupling`: the ``[device]`` table (:class:`DeviceConfig`) and the spring-damper
  :class:`VirtualCoupling` between the handle and the master's hand;
- :mod:`.udp`: ``udp://HOST:PORT``, an external program (packet format in its docstring);
- :mod:`.touch`, :mod:`.forcedimension`: vendor SDK adapters (optional ``[devices]`` extra).

The scripted operator (``--device scenario``) needs no device, and the viewer's mouse
(``--device mouse``) is a force source of the viewer (``teleop_sim.apps.live_viewer``).
"""

from teleop_sim.core.devices.base import Device, DeviceInfo, HandleState, saturate
from teleop_sim.core.devices.coupling import DeviceConfig, VirtualCoupling

__all__ = ["Device", "DeviceConfig", "DeviceInfo", "HandleState", "VirtualCoupling", "saturate"]
