#!/usr/bin/env python3
"""Print a bag's topics, types, counts, duration and rates (same as `archie_bag_info`).

    python scripts/bag_info.py runs/<stamp>/bag
"""
from archie_bags.info import main

if __name__ == "__main__":
    main()
