"""Small gymnasium environments written the way a user would, for the own-environment tests."""
