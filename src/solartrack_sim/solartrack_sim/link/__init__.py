"""
The hardware link: what talks to the STM32 board, or stands in for it.

- :mod:`.protocol`: the serial protocol (COBS frames, CRC-16, the message layouts), shared
  with the firmware (firmware/README.md);
- :mod:`.bridge`: the bridge's configuration (counts to angles, homing, limits); the node is
  :mod:`solartrack_sim.nodes.stm32_bridge`;
- :mod:`.board`: the board's loop on the plant's kernels (the virtual board's core);
- :mod:`.virtual_board`: ``solartrack board``, a virtual board on a pseudo-terminal.

The plant (the package's other half) and the link publish the same topics with the same
parameters, so the controller never knows which one it talks to.
"""
