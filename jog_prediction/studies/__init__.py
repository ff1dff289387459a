"""Studies: the thesis's result sets (config/studies/*.yaml) solved case by case and compared.

``study.py`` reads and checks a study file (a base task and named cases as overrides); ``runner.py`` runs
its cases as ``jog-predict solve`` processes, a few at a time, and writes the study's figures and table
(``jog-study run``, docs/studies.md). ROS-free; the solver runs only in the child processes.
"""
from .study import Case, Study, StudyError, load_study, shipped_studies

__all__ = ["Case", "Study", "StudyError", "load_study", "shipped_studies"]
