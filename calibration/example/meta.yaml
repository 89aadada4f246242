robot: designs/ujtdcr-170.yaml
fibre_ends_at_tip: true
notes: simulated by ujtool simulate (seed 3); true parameters in truth.yaml
