"""``python -m tbtl_learner.study``: the study's command line (:mod:`tbtl_learner.study.cli`)."""

from tbtl_learner.study.cli import main

raise SystemExit(main())
