"""What a run leaves on disk and on screen: its files (summary.json, timeseries.csv,
scenario.json), the PNG plots, the definitive survey (survey.csv), the end-of-well report
(report.html) and the one-screen summary `drilltwin run` prints."""
