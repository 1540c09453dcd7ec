# The app image for deploy/compose.yaml. Build from the repository root:
#   docker build -f deploy/Dockerfile -t robot-dynamics-lab .
FROM python:3.11-slim
WORKDIR /src
COPY . /src
RUN pip install --no-cache-dir "/src[cluster]" && rm -rf /src
WORKDIR /srv
EXPOSE 8080
ENTRYPOINT ["robot-dynamics-lab"]
