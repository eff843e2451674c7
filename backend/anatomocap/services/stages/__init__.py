"""The stages of a processing job, one module a stage (``detect``, ``triangulate``, ``augment``,
``joint_centres``, ``kinematics``, ``report``, ``export``), each declaring its :class:`~.base.Stage` record;
``registry`` is the one source of their names and order, ``plans`` runs one (plan, compute, record)."""
