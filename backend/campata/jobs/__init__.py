"""Background jobs (IFC parsing): the runner (:mod:`campata.jobs.runner`) and the child-process
isolation of the converter (:mod:`campata.jobs.isolation`)."""
