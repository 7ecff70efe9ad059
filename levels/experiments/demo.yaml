# The demo experiment: vtlab's own 21 levels (run by `vtlab serve` when no --experiment is given).
# Eight unmatched levels, six matched pairs (each participant plays one member of each, balanced),
# a practice level first. Field reference: server/experiment.py.
id: demo
title: Virtual Tools
version: "1"
consent: |
  This is a demonstration of the Virtual Tools experiment. You will solve physics puzzles by placing one
  object into a scene and watching what happens. No personal information is collected; your placements,
  their times and basic facts about your browser (size, language, time zone) are recorded for research.
  By continuing you agree to take part. You may stop at any time by closing the page.
instructions: |
  In each level, get the red object into the green goal. Choose one of the three tools, then click in the
  scene to place it; the scene then runs and you see whether it worked. Places that overlap other objects
  or grey areas are not allowed. You can try as often as you like. Each level has a two-minute limit;
  you may move on when you have solved it or when the time is up. The first level is a practice level.
practice: Practice
levels: [Basic, Bridge, Catapult, Chaining, Gap, SeeSaw, Unbox, Unsupport]
pairs:
  Falling: [Falling_A, Falling_B]
  Launch: [Launch_A, Launch_B]
  Prevention: [Prevention_A, Prevention_B]
  Shafts: [Shafts_A, Shafts_B]
  Table: [Table_A, Table_B]
  Towers: [Towers_A, Towers_B]
time_limit_s: 120
completion_codes:
  completed: VTLAB-DEMO-COMPLETE
  declined: VTLAB-DEMO-NOCONSENT
redirect_url: https://app.prolific.com/submissions/complete?cc={code}
