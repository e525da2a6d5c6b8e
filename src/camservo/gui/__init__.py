"""`camservo gui`: the operator's web page for one deployment, served by FastAPI.

hub.py owns the session's one camera and one robot link; steps.py runs the deployment's
steps on them; app.py is the HTTP API and the page; server.py opens the devices (or the
simulator as a service) and runs uvicorn.
"""
