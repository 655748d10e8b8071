servo:
  law:
    lambda: 1
