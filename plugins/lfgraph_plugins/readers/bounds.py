"""Bounds on the counts the light-field readers read from files, checked before anything is allocated."""

#: Most views along one axis of a light field (Illum 15, Stanford gantry 17, HCI 9).
MAX_VIEWS_PER_AXIS = 256
#: Most views of a light field in all.
MAX_VIEWS = 4096
