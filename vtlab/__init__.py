"""vtlab's command line: ``vtlab --help`` lists the commands."""
