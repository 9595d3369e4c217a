"""archie_bringup: The Archie walk: starts the nodes as processes, records, supervises and analyses a run."""
