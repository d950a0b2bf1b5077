"""Diagnosis of a ride, one job per module.

- ``options``: the options and their command-line arguments; ``run``: one run (spectrum peaks,
  events, jolts, heights); ``lift``: across the runs of a lift (rail or car/drive, joints);
  ``modal``: output-only modes; ``text``: the text summary; ``serialise``: the JSON form;
- ``diagplot``: the figures; ``files``: analysed files with their figures (the command line's work);
- ``diagnose``: the public entry, re-exporting the above.
"""
