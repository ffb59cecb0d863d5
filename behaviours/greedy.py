"""The greedy PCM ablation (paper Table 2, "+PCM"): ranked candidates, no FSEC states.

Memory without an executive: each tick the top viable candidate becomes i*, and STOP
comes as soon as its docking point is reached (``trees/ablation/pcm.yaml``).

Every leaf reads and writes only the keys it declares (READS / WRITES).
"""

from __future__ import annotations

from py_trees.common import Status

from consistnav_bt.leaves import ExecutiveLeaf, Param
from consistnav_bt.task import STOP

OK, NO = Status.SUCCESS, Status.FAILURE


class GreedySelectCandidate(ExecutiveLeaf):
    """The "+PCM" ablation: each tick, the top viable candidate by pi becomes i* (or -1).

    No commitment: the choice can change every tick. With ``tau_itm`` above 0, only
    candidates whose ITM history ``iota_bar`` is at least ``tau_itm`` are ranked: the memory's
    image-text evidence suppresses hypotheses the ITM model rejects (wall patches and
    furniture of other categories that the detector keeps calling the target). Always SUCCESS.

    Usage in YAML::

        - GreedySelectCandidate: {tau_itm: 0.12}
    """

    PARAMS = {"tau_itm": Param(float, 0.0, "only candidates whose ITM history is at least this (0: all)", range=(0.0, 1.0))}
    READS = ("/memory/pcm", "/obs/step")
    WRITES = ("/exec/active",)

    def update(self) -> Status:
        mem = self.memory()
        i = -1 if mem is None else int(mem.top_viable(self.read("/obs/step"), min_itm=self.p.tau_itm))
        self.write("/exec/active", i)
        return OK


class GreedyStop(ExecutiveLeaf):
    """The "+PCM" ablation's stop rule: STOP when docked at i* (d_now <= r_stop) and i* has
    ``c_hat >= tau_conf`` and ``m+ >= m_obs`` - no verification window, no state machine.

    Usage in YAML::

        - PlanAction
        - GreedyStop: {r_stop: 0.28, tau_conf: 0.3, m_obs: 2}
    """

    PARAMS = {
        "r_stop": Param(float, 0.28, "stop within this planner distance of the docking point (m)", range=(0.0, 5.0)),
        "tau_conf": Param(float, 0.30, "minimum confidence c_hat of the candidate", range=(0.0, 1.0)),
        "m_obs": Param(int, 2, "minimum target frames m+ of the candidate", range=(1, 1000)),
    }
    READS = ("/memory/pcm", "/exec/active", "/exec/pursuit")
    WRITES = ("/plan/proposed_action",)

    def update(self) -> Status:
        mem, i = self.memory(), self.read("/exec/active")
        if mem is None or not 0 <= i < len(mem):
            return OK
        if (self.pursuit().candidate == i and self.pursuit().d_now <= self.p.r_stop
                and mem.c_hat[i] >= self.p.tau_conf and mem.m_plus[i] >= self.p.m_obs):
            self.write("/plan/proposed_action", STOP)
        return OK
