"""The codes the files store as integers, as enums: the file keeps the integer (CF flag_values,
flag_masks), the code reads ``Status.ARRESTS``, ``Fidelity.FULL``, ``Reason.AUDIT in reasons``.

One place for each vocabulary; the tables the files and messages use (``granular.STATUS``,
``study.FIDELITY_CODES``, ``study.FULL_REASONS``) are derived from these.
"""

from __future__ import annotations

from enum import IntEnum, IntFlag


class Meaning:
    """The CF flag meaning of a code: its member name in lower case."""

    @property
    def meaning(self) -> str:
        return self.name.lower()


class Status(Meaning, IntEnum):
    """Validity status of a sample (``status`` in every file); 0 and 1 are valid (:data:`VALID`)."""

    FLOWING = 0
    ARRESTS = 1
    FINAL_SLOPE_AT_OR_ABOVE_DENSE_LIMIT_K = 2
    INITIAL_SLOPE_AT_OR_ABOVE_DENSE_LIMIT_K = 3
    NO_INITIAL_FLOW_TAN_PHI0_AT_OR_BELOW_ALPHA = 4
    FULL_MODEL_STEP_LIMIT_REACHED = 5
    FULL_MODEL_LEFT_ITS_DOMAIN = 6
    FULL_MODEL_NEEDED_AN_EFFECT_THE_SCENE_LACKS = 7
    REDUCED_MODEL_ROOT_NOT_CONVERGED = 8
    FULL_MODEL_DID_NOT_RELAX_BEFORE_T_END = 9
    FLOW_DOES_NOT_ARREST_IN_AN_ARREST_SCENE_TAN_PHI1_ABOVE_ALPHA = 10
    NO_FLOW_FROM_REST_TAN_PHI1_AT_OR_BELOW_ALPHA = 11


#: The statuses of a sample inside the model.
VALID = (Status.FLOWING, Status.ARRESTS)


class Fidelity(Meaning, IntEnum):
    """The fidelity that produced a sample (``fidelity_used``)."""

    CLOSED_FORM = 1
    REDUCED = 2
    FULL = 3


class Reason(Meaning, IntFlag):
    """Why the full model ran on a sample (bits of ``full_reason``, CF flag_masks)."""

    RATIO_ABOVE_THRESHOLD = 1
    AUDIT = 2
    BED_LAG_ESCALATION = 4
    FULL_FIDELITY = 8


def meanings(codes) -> dict[int, str]:
    """``{integer: meaning}`` of an enum, in its order (the form the files' flag attributes take)."""
    return {int(c): c.meaning for c in codes}


#: Validity codes and their meanings (the files' flag_values / flag_meanings); see :class:`Status`.
STATUS = meanings(Status)
