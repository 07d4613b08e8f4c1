"""`teleopd study`: the paper's experiment with a person at the stick (study file, order,
trials flown by the real daemon against the mock, a live view, the study folder, the report)."""
