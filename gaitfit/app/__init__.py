"""The programs: analyze, batch, report and the ``gaitfit`` command line."""
