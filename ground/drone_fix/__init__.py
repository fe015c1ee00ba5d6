"""The drone seen by the pad camera: its beacon found, located and searched for frame by frame; the evaluation apart."""
