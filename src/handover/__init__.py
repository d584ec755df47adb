"""Reactive human-to-robot handover: the ROS-free core of the ``handover`` package."""
