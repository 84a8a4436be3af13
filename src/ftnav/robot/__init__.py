"""ftnav.robot."""
