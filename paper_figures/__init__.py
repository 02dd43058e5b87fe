"""Scripts that regenerate the results of Belkin & Semenov (2016) with skroll; see make_all.py."""
