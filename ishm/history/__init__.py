"""A bridge's frequency history: every identification stored, compensated for temperature, watched for change.

* :func:`open_store` — the history store (SQLite file by default, PostgreSQL by URL), with its schema
  created and migrated (:mod:`ishm.history.schema`); :class:`HistoryRecord` is one stored campaign.
* :func:`plan_campaigns`, :func:`identify_campaigns` — crossings grouped by bridge and campaign window,
  identified on local workers or a Dask cluster, the records returned to the caller.
* :func:`read_temperature_csv`, :func:`attach_temperatures` — the temperature at each campaign.
* :func:`fit_compensation` — the bilinear temperature model with a freezing branch, weighted least
  squares with an extra scatter term; its residuals with their uncertainty.
* :func:`design_cusum`, :func:`detect_change` — a CUSUM with a stated in-control average run length,
  alerts with the change's start and size.
* :func:`export_records` (CSV, Parquet), :func:`ishm.history.plotting.plot_history`.
"""

from ishm.history.campaigns import CampaignJob, identify_campaigns, plan_campaigns
from ishm.history.compensate import Compensation, Residuals, fit_compensation
from ishm.history.detect import Alert, CusumDesign, Detection, arl_markov, arl_siegmund, design_cusum, detect_change
from ishm.history.export import export_records
from ishm.history.monitor import BridgeMonitoring, monitor_bridge, monitor_bridges
from ishm.history.record import HistoryRecord, parse_utc, record_from_identification
from ishm.history.schema import SCHEMA_VERSION
from ishm.history.store import DEFAULT_DB, AddOutcome, HistoryStore, open_store
from ishm.history.temperature import TemperatureSeries, attach_temperatures, read_temperature_csv

__all__ = ["HistoryRecord", "record_from_identification", "parse_utc", "HistoryStore", "AddOutcome", "open_store",
           "DEFAULT_DB", "SCHEMA_VERSION", "CampaignJob", "plan_campaigns", "identify_campaigns",
           "TemperatureSeries", "read_temperature_csv", "attach_temperatures", "Compensation", "Residuals",
           "fit_compensation", "CusumDesign", "Alert", "Detection", "design_cusum", "detect_change", "arl_siegmund",
           "arl_markov", "export_records", "BridgeMonitoring", "monitor_bridge",
           "monitor_bridges"]
