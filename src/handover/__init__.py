"""Reactive human-to-robot handover: the ROS-free core of the ``handover`` package.

``extend_path`` lets the generated ``handover.msg`` (in the catkin devel space) and this
source tree form one package, whichever of the two comes first on ``sys.path``.
"""

from pkgutil import extend_path

__path__ = extend_path(__path__, __name__)
