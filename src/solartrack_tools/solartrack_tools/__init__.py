"""
The old home of the ``solartrack`` command, the engine, the report, the studies and the supervisor.

Deprecated: its contents moved to packages named after what they hold (docs/design.md, the
package map). What is left are the old ``ros2 run solartrack_tools metrics|supervisor|
solartrack`` names, kept for one release: each prints a deprecation line and runs the new
executable. This package goes in the next release.
"""
