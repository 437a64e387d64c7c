"""The interactive door env: an MJCF mobile manipulator and a hinged, latched door, in MJX."""
