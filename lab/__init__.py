"""lab: the room above the service, never on a drone: the sim's flight library, the study, the
simulated ground station and pilot stick, the fault rig, and the lab's commands (`teleopd sim`,
`mock-vehicle`, `replay`, `experiment`, `study`), which join the command line through the entry
points of pyproject.toml. It stands on daemon/ and sim/; bench/ stands on it.
"""
