"""Per-trial faults: what quarantines a trial, as a code and a message naming file and fault."""

from __future__ import annotations

import dataclasses

# Quarantine codes and what each means (the report counts trials per code).
CODES: dict[str, str] = {
    "missing_file": "a required file of the trial is absent",
    "bad_csv": "a CSV is empty, truncated, has a wrong header or a wrong number of fields",
    "bad_value": "a value is not a finite number, or a required field is empty",
    "time_order": "time does not increase from one sample to the next",
    "time_base": "the tracks of the trial are not on one time base",
    "unknown_object": "an object, interaction type or file name that the dataset does not define",
    "not_in_results": "a trial folder with no row in trial_results.csv",
    "no_folder": "a trial_results.csv row with no trial folder",
    "bad_results_row": "the trial's row in trial_results.csv is malformed",
    "unknown_participant": "the participant is not in participant_list.csv",
}


@dataclasses.dataclass(frozen=True)
class Fault:
    """Why a trial is quarantined: `code` (a key of CODES) and a one-line `message`."""

    code: str
    message: str

    def __post_init__(self):
        if self.code not in CODES:
            raise ValueError(f"unknown fault code {self.code!r}; valid: {sorted(CODES)}")


class TrialFault(Exception):
    """Raised inside per-trial code; the caller quarantines the trial with `fault`."""

    def __init__(self, code: str, message: str):
        super().__init__(message)
        self.fault = Fault(code, message)
