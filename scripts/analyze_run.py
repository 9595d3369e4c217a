#!/usr/bin/env python3
"""Analyse a run bag: figures, CSVs, summary.json, report.md (same as `archie_analyze`).

    python scripts/analyze_run.py runs/<stamp>/bag --out runs/<stamp>/analysis
"""
from archie_analysis.cli import main

if __name__ == "__main__":
    main()
