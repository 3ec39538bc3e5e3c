# a scenario that was never written

# nothing here
