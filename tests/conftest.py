import sys
from pathlib import Path

# the shared problem set (tests/problems.py) is imported by several test files
sys.path.insert(0, str(Path(__file__).parent))
