"""Running trials: timing, one trial per fresh process, and writing results."""
