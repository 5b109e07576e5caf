"""The bad-input harness of tests/test_bad_input.py: corruption strategies, the ready arguments, the registry."""
