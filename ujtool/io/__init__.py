"""Files in and out: the robot description (typed, validated) and its text writer,
datasets, strict YAML, atomic writes and output checks."""
