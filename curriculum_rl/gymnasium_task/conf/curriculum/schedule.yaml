# One stage per value of the knobs listed in curriculum.params.knobs (gymnasium tasks).
name: schedule
