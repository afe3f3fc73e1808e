"""Design studies: many offline runs of laws, roads and vehicles, and their table
(``sus sweep``, docs/studies.md). Plain numpy, no ROS."""
