"""The rig's orchestration in Python: launching and stopping the programs (procs), loading
their CSV and JSON results (results), angle wrap (angles), finding or building the binaries
(bins), the fault scripts' JSON line (faultline), JUnit XML (junit), command lines (cli), the
fault campaign (campaign) and the summary of scripts/hil.sh (hil). Standard library only.

Run with PYTHONPATH=scripts (the wrappers in scripts/ do that): python3 -m rig.campaign --help.
The process protocol and where each concern lives: docs/rig.md.
"""
