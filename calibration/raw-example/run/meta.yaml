robot: designs/ujtdcr-170.yaml
start_utc: '2026-12-16T10:00:00.000000Z'
notes: 'simulated by ujtool simulate --instruments (an actuate log with holds)

  outcome: completed'
