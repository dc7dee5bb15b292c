"""The naming rule of a controller set's nodes (`topics.set_node_names`, read back by
`topics.set_of`), against names written out by hand."""

import pytest

from suspension_ros import topics as T


def test_a_sets_node_names_are_written_out_and_read_back():
    assert T.set_node_names("", True) == ["/body_controller", "/fr/strut_controller", "/fl/strut_controller",
                                          "/rl/strut_controller", "/rr/strut_controller"]
    assert T.set_node_names("/adaptive", False) == ["/adaptive/fr/strut_controller", "/adaptive/fl/strut_controller",
                                                    "/adaptive/rl/strut_controller", "/adaptive/rr/strut_controller"]
    assert [T.set_of(n) for n in T.set_node_names("/adaptive", True)] == \
        [("/adaptive", None), ("/adaptive", "fr"), ("/adaptive", "fl"), ("/adaptive", "rl"), ("/adaptive", "rr")]


@pytest.mark.parametrize("fqn", ["/plant", "/passive/plant", "/metrics", "/xx/strut_controller", "body_controller",
                                 "/a/b/body_controller", "/a/b/fr/strut_controller", "//body_controller"])
def test_other_names_are_no_controller_nodes(fqn):
    assert T.set_of(fqn) is None


def test_the_sets_of_a_graph_root_first():
    graph = T.node_keys(True, [("adaptive", True), ("passive_law", False)])
    assert T.controller_sets(graph) == [("", True), ("/adaptive", True), ("/passive_law", False)]


def test_a_set_that_joined_is_found_once_its_four_valve_commands_are_there():
    graph = T.node_keys(True, [("adaptive", True)])
    struts = {f"/late/{c}/valve_command" for c in ("fr", "fl", "rl", "rr")}
    launched = {f"/adaptive/{c}/valve_command" for c in ("fr", "fl", "rl", "rr")}
    seen = launched | struts | {"/late/fr/requested_force", "/half/fr/valve_command", "/passive/fr/valve_command"}
    assert T.runtime_sets(seen, graph) == {"late": False}     # its body level is not complete yet
    assert T.runtime_sets(seen, graph, known={"late"}) == {}
    assert T.runtime_set_topics(seen, {"late"}) == sorted(struts | {"/late/fr/requested_force"})
    body = {f"/late/{c}/requested_force" for c in ("fr", "fl", "rl", "rr")}
    assert T.runtime_sets(seen | body, graph) == {"late": True}
