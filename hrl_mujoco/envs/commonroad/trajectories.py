"""The recorded obstacles' trajectory states read straight from a CommonRoad file's XML tree.

commonroad-io's reader matches every trajectory state against its state classes, which is
most of the time it takes to read a file of recorded traffic (cProfile: 0.67 s of 0.88 s for
the 22 vehicles and 1249 trajectory states of USA_US101-4_1). The states of a recorded vehicle
have one form: time, position as a point, orientation and velocity, each an exact value (some
files add other numeric fields). ``read_trajectories`` reads those with the same ``int`` /
``float`` conversions of the element texts as commonroad-io, ``keep_first_states`` leaves
each trajectory its first state (so commonroad-io still sees a trajectory prediction), and
``tree_reader`` hands the tree to commonroad-io's XML reader for everything else. A file with
a state of any other form (DEU_A9-3_1's regions and intervals) gives None and is read by
commonroad-io whole (tests/envs/test_commonroad_reader_fast.py compares both readings of every
file of the set).
"""

from __future__ import annotations

from xml.etree import ElementTree

STATE_TAGS = ("orientation", "position", "time", "velocity")

# (time step, x [m], y [m], orientation [rad], velocity [m/s]) per state, in the file's order.
States = list[tuple[int, float, float, float, float]]


def _exact(node: ElementTree.Element) -> str | None:
    children = list(node)
    if len(children) != 1 or children[0].tag != "exact" or children[0].text is None:
        return None
    return children[0].text


def _number(node: ElementTree.Element) -> bool:
    """An exact value or an interval of numbers (a state field not read here)."""
    texts = {child.tag: child.text for child in node}
    if len(texts) != len(node) or set(texts) not in ({"exact"}, {"intervalStart", "intervalEnd"}):
        return False
    try:
        for text in texts.values():
            float(text or "")
    except ValueError:
        return False
    return True


def _state(node: ElementTree.Element) -> tuple[int, float, float, float, float] | None:
    parts = {child.tag: child for child in node}
    if len(parts) != len(node) or not set(STATE_TAGS) <= set(parts):
        return None
    if not all(_number(child) for tag, child in parts.items() if tag not in STATE_TAGS):
        return None
    position = list(parts["position"])
    if len(position) != 1 or position[0].tag != "point":
        return None
    point = {child.tag: child.text for child in position[0]}
    if set(point) != {"x", "y"} or None in point.values():
        return None
    time, orientation, velocity = (_exact(parts[k]) for k in ("time", "orientation", "velocity"))
    if time is None or orientation is None or velocity is None:
        return None
    return int(time), float(point["x"]), float(point["y"]), float(orientation), float(velocity)


def _dynamic(root: ElementTree.Element) -> list[ElementTree.Element]:
    """The dynamic obstacles' elements: ``dynamicObstacle`` (2020a), ``obstacle`` with role
    ``dynamic`` (2018b), as commonroad-io's reader takes them."""
    old = [o for o in root.findall("obstacle") if o.findtext("role") == "dynamic"]
    return root.findall("dynamicObstacle") + old


def read_trajectories(root: ElementTree.Element) -> dict[int, States] | None:
    """Each dynamic obstacle's trajectory states by obstacle id, or None where some state (or
    an obstacle id) has another form than the recorded vehicles' one. Other numeric state
    fields (acceleration, yaw rate, ...) are left to commonroad-io."""
    out: dict[int, States] = {}
    for node in _dynamic(root):
        trajectory = node.find("trajectory")
        if trajectory is None:
            continue
        try:
            key = int(node.get("id", ""))
        except ValueError:
            return None
        states = []
        for state_node in trajectory.findall("state"):
            state = _state(state_node)
            if state is None:
                return None
            states.append(state)
        if not states or key in out or len(states) != len(trajectory):
            return None
        out[key] = states
    return out


def keep_first_states(root: ElementTree.Element) -> None:
    """Removes every trajectory state after the first from the tree."""
    for node in _dynamic(root):
        trajectory = node.find("trajectory")
        if trajectory is not None:
            for state_node in list(trajectory)[1:]:
                trajectory.remove(state_node)


def tree_reader(path, tree: ElementTree.ElementTree):
    """commonroad-io's XMLFileReader for ``path`` that reads ``tree`` instead of parsing the
    file again."""
    from commonroad.common.reader.file_reader_xml import XMLFileReader

    class _TreeReader(XMLFileReader):
        def _parse_file(self) -> None:
            self._tree = tree

    return _TreeReader(path)
