servo:
  timeout_s: 45
  timeout_s: 30
