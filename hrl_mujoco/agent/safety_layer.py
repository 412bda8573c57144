"""A safety layer for an agent whose actions are the planner's proposals (``evaluate`` /
``benchmark --checkpoint RUN --safety-layer``, a run trained with ``--actions proposals``).

Before each decision is driven, the planner's forecast checks the nine proposals the agent can
take (planner_action's set: each lane the planner allows at the three speed levels, forecast
against the other vehicles and scored as the planner does, commonroad_planner.py). The agent's
actions are ranked by its networks (``ranked``: the greedy action first); the first whose
proposal the forecast finds safe is driven. Safe: the forecast neither drives into a vehicle
nor leaves the road (its score's multiplier is above 0; a contact the score's rule would not
count as the ego's fault, struck from behind or standing, keeps the planner's reduced
multiplier and counts as safe). An action whose lane the planner does not
propose is not checked and is passed over; where no action is safe, the greedy one is driven.

This is the layer of safe reinforcement learning for lane changes, which verifies an agent's
action before it is executed and replaces it by a verified one (Krasowski, Wang and Althoff
2020, with set-based prediction on CommonRoad). Here the check is the planner's point
forecast of the recorded traffic: it verifies nothing formally, and it gives the agent the
planner's knowledge of the traffic's future that the agent's observation lacks. Results with
the layer are labelled so (``LABEL``) and stand beside the agent's own.
"""

from __future__ import annotations

from collections.abc import Sequence

from hrl_mujoco.agent.commonroad_planner import proposals
from hrl_mujoco.agent.proposal_actions import ProposalPolicy, level_actions, level_speeds

LABEL = "safety layer"


class SafeProposalPolicy(ProposalPolicy):
    """A proposal-action policy (``ProposalPolicy``) through the layer: ``safe_action`` of
    the policy's ranked actions."""

    def action(self, env) -> tuple[int, int]:
        return safe_action(env, self.policy.ranked(env.observation()))


def safe_actions(env) -> set[tuple[int, int]]:
    """The (option, choice) pairs whose proposal the planner's forecast finds safe now."""
    scored = proposals(env, speeds_for=level_speeds, hurry=False, emergency=False, offsets=())
    return {a for p, a in zip(scored, level_actions(scored))
            if p.terms is not None and p.terms["multiplier"] > 0.0}


def safe_action(env, ranked: Sequence[tuple[int, int]]) -> tuple[int, int]:
    """The first of the agent's ranked actions whose proposal is safe (an option whose lane is
    absent is its fallback lane's, as the env drives it); the first action where none is."""
    safe = safe_actions(env)
    for option, choice in ranked:
        if (env.option_lane(int(option))[0], int(choice)) in safe:
            return int(option), int(choice)
    option, choice = ranked[0]
    return int(option), int(choice)
