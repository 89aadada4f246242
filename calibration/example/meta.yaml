robot: designs/ujtdcr-170.yaml
notes: simulated by ujtool simulate (seed 3); true parameters in truth.yaml
