"""ftnav.sensors."""
